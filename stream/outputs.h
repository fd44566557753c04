#pragma once
// The outputs a command line asks for (--live-link HOST:PORT, --osc HOST:PORT), opened once for
// `mofrag stream` (a take of weights) and `mofrag puppet` (a live feed through the solver).
#include <memory>
#include <string>
#include <vector>

#include "stream/udp_out.h"

namespace mofrag::stream {

/// What to open: empty endpoints are left out.
struct OutputOptions {
    std::string live_link;           ///< "HOST:PORT" of Live Link Face packets, or ""
    std::string osc;                 ///< "HOST:PORT" of OSC, or ""
    std::string subject = "mofrag";  ///< Live Link subject name
    std::string device_id;           ///< Live Link device id; "" = a random UUID
    std::string osc_prefix = "/mofrag";
    bool osc_messages = false;       ///< one OSC datagram per message instead of a bundle per frame
    double rate_hz = 60;             ///< frame rate Live Link packets announce
};

/// Opens every output asked for. Throws UsageError (none asked for, a bad endpoint, prefix or
/// rate; the message names the option) and Error (a host that does not resolve, naming it).
std::vector<std::unique_ptr<FaceOutput>> open_outputs(const OutputOptions& options);

}  // namespace mofrag::stream
