#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>

#include "app/commands.h"
#include "app/feed_args.h"
#include "capture/feed_monitor.h"
#include "capture/feed_stop.h"
#include "capture/recorder.h"
#include "capture/session_log.h"
#include "capture/vicon_client.h"
#include "core/error.h"

namespace mofrag::app {

namespace {

struct RecordArgs : FeedArgs {
    std::string out;
    std::string raw;
    bool json = false;
};

int run_record(const RecordArgs& a) {
    capture::ClientOptions o = client_options(a, 0.1);
    if (a.out.empty()) throw UsageError("--out is required");
    capture::install_stop_signals();
    std::unique_ptr<capture::SessionLogWriter> raw;
    if (!a.raw.empty()) {
        raw = std::make_unique<capture::SessionLogWriter>(a.raw, a.feed);
        o.session_log = raw.get();
    }
    capture::Recorder recorder(a.out);
    capture::FeedMonitor monitor;
    capture::ViconClient client(o);
    client.start();
    const bool live = isatty(2) != 0;
    using clock = std::chrono::steady_clock;
    const auto t0 = clock::now();
    auto last_frame = t0, last_print = t0;
    std::int64_t count = 0;
    auto since = [&](clock::time_point t) { return std::chrono::duration<double>(clock::now() - t).count(); };
    while (!capture::stop_requested()) {
        if (a.seconds > 0 && since(t0) >= a.seconds) break;
        if (a.idle_s > 0 && since(last_frame) >= a.idle_s) break;
        auto f = client.next();
        if (f) {
            recorder.append(*f, client.layout(), client.rate_hz());
            monitor.add(*f, client.layout());
            last_frame = clock::now();
            ++count;
        } else if (client.finished()) {
            break;
        }
        recorder.tick(since(t0));
        if (a.frames > 0 && count >= a.frames) break;
        if (live && since(last_print) >= 1.0) {
            last_print = clock::now();
            std::fprintf(stderr, "\rrecording: %s", capture::summary_line(monitor.summary(client.stats(), client.rate_hz())).c_str());
        }
    }
    client.stop();
    // Frames still queued in the client were received: keep them (unless a frame limit says no).
    while (a.frames == 0 || count < a.frames) {
        auto f = client.next();
        if (!f) break;
        recorder.append(*f, client.layout(), client.rate_hz());
        monitor.add(*f, client.layout());
        ++count;
    }
    recorder.close();
    if (live) std::fprintf(stderr, "\n");
    const auto s = monitor.summary(client.stats(), client.rate_hz());
    const auto& r = recorder.stats();
    if (a.json) {
        auto j = nlohmann::json::parse(capture::summary_json(s));
        j["out"] = a.out;
        j["file_frames"] = r.frames;
        j["gap_frames"] = r.gap_frames;
        j["skipped"] = r.skipped;
        if (raw) j["raw_records"] = raw->records();
        std::cout << j.dump() << '\n';
    } else {
        std::cout << "mofrag record: " << a.out << ": " << r.frames << " frames (" << r.gap_frames
                  << " gap frames written occluded); " << capture::summary_line(s) << '\n';
    }
    if (!recorder.is_open() && r.frames == 0) {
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
