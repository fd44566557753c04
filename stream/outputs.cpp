#include "stream/outputs.h"

#include <optional>
#include <tuple>

#include "core/error.h"
#include "stream/live_link_packet.h"

namespace mofrag::stream {

std::vector<std::unique_ptr<FaceOutput>> open_outputs(const OutputOptions& o) {
    if (o.live_link.empty() && o.osc.empty()) throw UsageError("give --live-link HOST:PORT, --osc HOST:PORT or both");
    if (!(o.rate_hz > 0 && o.rate_hz <= 1000)) throw UsageError("--rate must be in (0, 1000] frames per second");
    std::optional<Endpoint> live_link_to, osc_to;
    if (!o.live_link.empty()) live_link_to = parse_endpoint(o.live_link, "--live-link");
    if (!o.osc.empty()) osc_to = parse_endpoint(o.osc, "--osc");
    if (o.osc_prefix.empty() || o.osc_prefix.front() != '/') throw UsageError("--osc-prefix must start with '/'");
    std::vector<std::unique_ptr<FaceOutput>> outputs;
    if (live_link_to) {
        LiveLinkIdentity id;
        id.device_id = o.device_id.empty() ? random_device_id() : o.device_id;
        id.subject = o.subject;
        std::tie(id.rate_numerator, id.rate_denominator) = live_link_rate(o.rate_hz);
        try {
            outputs.push_back(std::make_unique<LiveLinkSender>(*live_link_to, id));
        } catch (const UsageError& e) {
            throw UsageError(std::string("--live-link: ") + e.what());
        } catch (const Error& e) {
            throw Error(std::string("--live-link: ") + e.what());
        }
    }
    if (osc_to) {
        try {
            outputs.push_back(std::make_unique<OscSender>(*osc_to, !o.osc_messages, o.osc_prefix));
        } catch (const Error& e) {
            throw Error(std::string("--osc: ") + e.what());
        }
    }
    return outputs;
}

}  // namespace mofrag::stream
