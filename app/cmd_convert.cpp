#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>

#include "app/commands.h"
#include "core/error.h"
#include "replay/frame_range.h"
#include "replay/output_lock.h"
#include "replay/take_io.h"

namespace mofrag::app {

namespace {

struct ConvertArgs {
    std::string in, out, frames;
    bool strict = false;
    bool json = false;
};

int run_convert(const ConvertArgs& a) {
    if (a.in == a.out) throw UsageError("convert: input and output are the same file");
    replay::C3dReadOptions o;
    o.strict = a.strict;
    const Take take = replay::cut_take(replay::read_take(a.in, o), a.frames.empty() ? replay::FrameRange{} : replay::parse_frame_range(a.frames));
    // Never over a take another mofrag process is still writing (a recording in progress).
    const replay::OutputLock lock = replay::OutputLock::acquire(a.out, "take");
    replay::write_take(a.out, take);
    std::int64_t valid = 0;
    for (const auto& f : take.frames) valid += f.valid_count();
    if (a.json) {
        nlohmann::json j{{"in", a.in},           {"out", a.out},
                         {"point_count", take.marker_count()}, {"frame_count", take.frame_count()},
                         {"point_rate", take.rate_hz}, {"valid_samples", valid},
                         {"event_count", take.events.size()}};
        std::cout << j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace) << "\n";
    } else {
        std::cout << a.in << " -> " << a.out << ": " << take.marker_count() << " points, " << take.frame_count()
                  << " frames at " << take.rate_hz << " Hz, " << valid << " valid samples\n";
    }
    return 0;
}

}  // namespace

void add_convert_command(CLI::App& app, Run& run) {
    auto args = std::make_shared<ConvertArgs>();
    auto* sub = app.add_subcommand("convert", "Convert between C3D and TRC (or normalise a C3D)");
    sub->add_option("in", args->in, "input take (.c3d, .trc)")->required();
    sub->add_option("out", args->out, "output take (.c3d, .trc); C3D is written as Intel float")->required();
    sub->add_option("--frames", args->frames, "A:B: only frames A..B (inclusive frame numbers as stored; A: or :B open)");
    sub->add_flag("--strict", args->strict, "reject badly formatted input instead of reading what is readable");
    sub->add_flag("--json", args->json, "print the summary as one JSON object");
    sub->callback([&run, args] { run = [args]() -> int { return run_convert(*args); }; });
}

}  // namespace mofrag::app
