#include <unistd.h>

#include <cstdio>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>

#include "app/commands.h"
#include "app/feed_args.h"
#include "capture/feed_record.h"
#include "capture/feed_stop.h"
#include "core/error.h"

namespace mofrag::app {

namespace {

struct RecordArgs : FeedArgs {
    std::string out;
    std::string raw;
    bool json = false;
};

int run_record(const RecordArgs& a) {
    capture::FeedRecordOptions o;
    o.client = client_options(a, 0.1);
    o.out = a.out;
    o.raw = a.raw;
    o.feed = a.feed;
    o.frames = a.frames;
    o.seconds = a.seconds;
    o.idle_s = a.idle_s;
    o.progress = isatty(2) != 0;
    capture::install_stop_signals();
    const auto s = capture::record_feed(o);
    const auto& r = s.file;
    if (a.json) {
        auto j = nlohmann::json::parse(capture::summary_json(s.feed));
        j["out"] = a.out;
        j["file_frames"] = r.frames;
        j["gap_frames"] = r.gap_frames;
        j["skipped"] = r.skipped;
        j["segments"] = r.segments;
        j["outage_frames"] = r.outage_frames;
        if (s.raw) {
            j["raw_records"] = s.raw_records;
            j["raw_failures"] = s.raw_failures;
        }
        std::cout << j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace) << '\n';
    } else {
        std::cout << "mofrag record: " << a.out << ": " << r.frames << " frames (" << r.gap_frames
                  << " gap frames written occluded";
        if (r.segments > 1)
            std::cout << "; " << r.segments << " segments, " << r.outage_frames << " outage frames occluded";
        std::cout << "); " << capture::summary_line(s.feed) << '\n';
    }
    if (s.raw_failures > 0) {
        std::fprintf(stderr, "mofrag: %s: cannot write the raw session log: %s; recording stopped\n", a.raw.c_str(),
                     s.raw_error.empty() ? "write failed" : s.raw_error.c_str());
        return 1;
    }
    if (r.frames == 0) {
        std::fprintf(stderr, "mofrag: record: no frames received from %s\n", a.feed.c_str());
        return 1;
    }
    return 0;
}

}  // namespace

void add_record_command(CLI::App& app, Run& run) {
    auto a = std::make_shared<RecordArgs>();
    auto* sub = app.add_subcommand("record", "Record a Vicon DataStream feed to C3D (and a raw session log)");
    add_feed_options(sub, *a);
    sub->add_option("--out", a->out, "C3D file to write")->required();
    sub->add_option("--raw", a->raw, "also write a raw session log (.mfl)");
    sub->add_flag("--json", a->json, "print the summary as JSON");
    sub->callback([a, &run] { run = [a] { return run_record(*a); }; });
}

}  // namespace mofrag::app
