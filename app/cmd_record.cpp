#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "app/commands.h"
#include "app/feed_args.h"
#include "capture/feed_record.h"
#include "capture/feed_stop.h"
#include "core/clock.h"
#include "core/error.h"
#include "hardware/hid.h"
#include "hardware/reference_video.h"
#include "hardware/trigger.h"

namespace mofrag::app {

namespace {

struct RecordArgs : FeedArgs {
    std::string out;
    std::string raw;
    std::string video;       ///< /dev/videoN or a video file; empty: no video
    std::string video_size;  ///< WxH@FPS for a camera
    std::string trigger;     ///< VID:PID[:MAP.json]: a pedal starts, stops and marks the take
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
    // Markers and video are stamped on this one clock, so the table can put them side by side.
    SteadyClock clock;
    o.client.clock = &clock;
    // A pedal fails at once, before the feed is reached, and nothing is recorded without it.
    std::shared_ptr<hardware::UsbTrigger> trigger;
    if (!a.trigger.empty()) {
        std::string why;
        if (!o.valid(&why)) throw UsageError(why);
        trigger = hardware::open_trigger(a.trigger);
        o.wait_for_start = true;
        o.commands = hardware::trigger_commands(trigger, [](const std::string& m) { std::fprintf(stderr, "mofrag: record: %s\n", m.c_str()); });
        if (!a.json) std::fprintf(stderr, "mofrag record: waiting for trigger %s to start the take\n", trigger->id().c_str());
    }
    std::unique_ptr<hardware::ReferenceVideo> video;
    if (!a.video_size.empty() && a.video.empty()) throw UsageError("--video-size needs --video");
    if (!a.video.empty()) {
        std::string why;
        if (!o.valid(&why)) throw UsageError(why);
        const auto mp4 = hardware::ReferenceVideo::video_path_for(a.out);
        if (std::filesystem::path(a.video) == mp4 || std::filesystem::path(a.video) == std::filesystem::path(a.out))
            throw UsageError("--video " + a.video + " would be overwritten by the recording");
        // The video must work before anything is recorded: a failure here is the one line the
        // user sees.
        video = std::make_unique<hardware::ReferenceVideo>(
            a.video, clock, a.video_size.empty() ? hardware::VideoMode{} : hardware::parse_video_mode(a.video_size));
        if (!a.json) std::fprintf(stderr, "mofrag record: video %s\n", video->info().format.c_str());
        o.on_first_frame = [&](double) {
            video->start(a.out);
            if (!video->note().empty()) std::fprintf(stderr, "mofrag: record: %s\n", video->note().c_str());
        };
        o.on_end = [&] { video->stop(); };
    }
    capture::install_stop_signals();
    const auto s = capture::record_feed(o);
    const auto& r = s.file;
    hardware::TakeVideo tv;
    const hardware::VideoRecordResult& vr = tv.video;
    if (video) {
        hardware::MocapTimeline timeline;
        timeline.first_frame_time_s = s.first_frame_time_s.value_or(0);
        timeline.rate_hz = r.rate_hz;
        timeline.first_frame = r.first_frame;
        timeline.frame_count = s.first_frame_time_s ? r.frames : 0;
        tv = video->finish(timeline);
    }
    const std::filesystem::path& table = tv.table;
    const std::string video_problem = r.frames > 0 ? tv.problem : "";
    if (a.json) {
        auto j = nlohmann::json::parse(capture::summary_json(s.feed));
        j["out"] = a.out;
        j["file_frames"] = r.frames;
        j["gap_frames"] = r.gap_frames;
        j["skipped"] = r.skipped;
        j["segments"] = r.segments;
        j["outage_frames"] = r.outage_frames;
        j["frames_lost"] = s.frames_lost;
        if (trigger) {
            j["trigger"] = {{"device", trigger->id()}, {"started", s.started}, {"stopped", s.stopped_by_command},
                            {"marks", s.marks}};
        }
        if (s.raw) {
            j["raw_records"] = s.raw_records;
            j["raw_failures"] = s.raw_failures;
        }
        if (video)
            j["video"] = {{"source", a.video},
                          {"file", vr.file.string()},
                          {"table", table.string()},
                          {"format", vr.source.format},
                          {"encoder", vr.encoder},
                          {"fps", vr.fps},
                          {"frames_captured", vr.frames_captured},
                          {"frames_written", vr.frames_written},
                          {"frames_dropped", vr.frames_dropped},
                          {"frames_lost", vr.frames_lost},
                          {"error", video_problem}};
        std::cout << j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace) << '\n';
    } else {
        std::cout << "mofrag record: " << a.out << ": " << r.frames << " frames (" << r.gap_frames
                  << " gap frames written occluded";
        if (r.segments > 1)
            std::cout << "; " << r.segments << " segments, " << r.outage_frames << " outage frames occluded";
        if (s.frames_lost > 0) std::cout << "; " << s.frames_lost << " frames lost to a full queue";
        std::cout << "); " << capture::summary_line(s.feed) << '\n';
        if (trigger)
            std::cout << "mofrag record: trigger " << trigger->id() << ": " << s.marks << " marks"
                      << (s.stopped_by_command ? ", stopped by the trigger" : "") << '\n';
        if (video && vr.frames_written > 0)
            std::cout << "mofrag record: " << vr.file.string() << ": " << vr.frames_written << " video frames ("
                      << vr.frames_dropped << " dropped by the encoder, " << vr.frames_lost << " lost by the source); "
                      << table.string() << '\n';
    }
    // Frames the recording could not keep up with are gaps in the take: never silently.
    if (s.frames_lost > 0)
        std::fprintf(stderr, "mofrag: record: warning: %s\n", capture::lost_frames_warning(s.frames_lost, o.client.queue_frames).c_str());
    if (s.raw_failures > 0) {
        std::fprintf(stderr, "mofrag: %s: cannot write the raw session log: %s; recording stopped\n", a.raw.c_str(),
                     s.raw_error.empty() ? "write failed" : s.raw_error.c_str());
        return 1;
    }
    if (!s.started) {
        std::fprintf(stderr, "mofrag: record: trigger %s never started the take; nothing recorded\n", a.trigger.c_str());
        return 1;
    }
    if (r.frames == 0) {
        std::fprintf(stderr, "mofrag: record: no frames received from %s\n", a.feed.c_str());
        return 1;
    }
    if (!video_problem.empty()) {
        std::fprintf(stderr, "mofrag: %s\n", video_problem.c_str());
        return 1;
    }
    return 0;
}

}  // namespace

void add_record_command(CLI::App& app, Run& run) {
    auto a = std::make_shared<RecordArgs>();
    auto* sub = app.add_subcommand("record", "Record a Vicon DataStream feed to C3D (and a raw session log, a reference video)");
    add_feed_options(sub, *a);
    sub->add_option("--out", a->out, "C3D file to write")->required();
    sub->add_option("--raw", a->raw, "also write a raw session log (.mfl)");
    sub->add_option("--video", a->video,
                    "record reference video from a camera (/dev/videoN) or a video file played as one: TAKE.mp4 and "
                    "its frame-time table TAKE.video.json beside --out");
    sub->add_option("--video-size", a->video_size, "camera format WxH@FPS, WxH or @FPS (default: the camera's own)");
    sub->add_option("--trigger", a->trigger,
                    "USB HID pedal or button box VID:PID[:MAP.json]: the take starts at its start (or toggle), ends at "
                    "its stop (or toggle) and mark puts a C3D event in it (see `mofrag devices`)");
    sub->add_flag("--json", a->json, "print the summary as JSON");
    sub->callback([a, &run] { run = [a] { return run_record(*a); }; });
}

}  // namespace mofrag::app
