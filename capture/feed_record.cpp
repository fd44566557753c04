#include "capture/feed_record.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <exception>
#include <memory>

#include "capture/feed_stop.h"
#include "capture/first_frame_time.h"
#include "capture/vicon_frames.h"
#include "capture/vicon_wire.h"
#include "core/error.h"

namespace mofrag::capture {

bool FeedRecordOptions::valid(std::string* why) const {
    auto bad = [why](const char* m) {
        if (why) *why = m;
        return false;
    };
    if (out.empty() && (!raw.empty() || wait_for_start)) return bad("--raw and a trigger need --out");
    if (frames < 0 || !(seconds >= 0) || !(idle_s >= 0)) return bad("--frames, --seconds and --idle must be ≥ 0");
    if (!raw.empty() && raw == out) return bad("--raw and --out must be different files");
    if (wait_for_start && !commands) return bad("waiting for a start needs the commands that give it");
    return client.valid(why);
}

FeedRecordSummary record_feed(const FeedRecordOptions& options) {
    std::string why;
    if (!options.valid(&why)) throw UsageError(why);
    // Both outputs are checked before anything connects: an unwritable path is the error the
    // user must see, not "no frames received".
    if (!options.out.empty()) check_output_writable(options.out);
    if (!options.raw.empty()) check_output_writable(options.raw);
    // The C3D is taken (Recorder locks it) before the raw log is created: a take another
    // process is recording is refused before any file is touched.
    std::optional<Recorder> recorder;
    if (!options.out.empty()) recorder.emplace(options.out);
    ClientOptions co = options.client;
    std::unique_ptr<SessionLogWriter> raw;
    if (!options.raw.empty()) {
        raw = std::make_unique<SessionLogWriter>(options.raw, options.feed);
        co.session_log = raw.get();
    }
    FeedMonitor monitor;
    ViconClient client(co);
    client.start();
    using clock = std::chrono::steady_clock;
    const auto t0 = clock::now();
    auto last_frame = t0, last_print = t0;
    std::int64_t count = 0;
    auto since = [&](clock::time_point t) { return std::chrono::duration<double>(clock::now() - t).count(); };
    auto raw_failed = [&] { return raw && raw->failures() > 0; };
    std::optional<double> first_receive_s;
    FirstFrameTime first_frame_time;
    bool restarted = false;
    bool recording = !options.wait_for_start, stop_command = false;
    std::int64_t marks_wanted = 0, marks = 0;
    auto t_start = t0;  // where --seconds counts from: the take's start when waiting for it
    auto poll_commands = [&] {
        if (!options.commands) return;
        for (const TakeCommand c : options.commands()) {
            const std::optional<bool> on = recording_after(c, recording);
            if (on && *on && !recording && !stop_command) {
                recording = true;
                t_start = clock::now();
            } else if (on && !*on && recording) {
                stop_command = true;
            } else if (c == TakeCommand::mark && recording) {
                ++marks_wanted;
            }
        }
    };
    auto take = [&](const MarkerFrame& f) {
        if (!first_receive_s) {
            first_receive_s = f.receive_time_s;
            if (options.on_first_frame) options.on_first_frame(f.receive_time_s);
        }
        restarted = restarted || client.restarted();
        if (recorder) {
            recorder->append(f, client.layout(), client.rate_hz(), client.restarted());
            // The take's first frame on the clock (a renumbered feed's frames do not count).
            if (!restarted) first_frame_time.add(f.index, f.receive_time_s, recorder->stats().rate_hz);
        }
        monitor.add(f, client.layout());
        ++count;
    };
    // A failing companion (on_first_frame) ends the recording like a stop condition: the C3D
    // is closed with what it holds, then the error goes to the caller.
    std::exception_ptr companion_error;
    try {
        while (!stop_requested() && !raw_failed()) {
            if (options.seconds > 0 && recording && since(t_start) >= options.seconds) break;
            if (options.idle_s > 0 && since(last_frame) >= options.idle_s) break;
            auto f = client.next();
            poll_commands();
            if (stop_command) break;
            if (f) {
                if (recording) take(*f);
                last_frame = clock::now();
            } else if (client.finished()) {
                break;
            }
            // A mark goes at the newest frame written (none before the take's first).
            for (; marks_wanted > 0; --marks_wanted)
                if (recorder && recorder->mark() >= 0) ++marks;
            if (recorder) recorder->tick(since(t0));
            if (options.frames > 0 && count >= options.frames) break;
            if (options.progress && since(last_print) >= 1.0) {
                last_print = clock::now();
                if (recording)
                    std::fprintf(stderr, recorder ? "\rrecording: %s" : "\r%s",
                                 summary_line(monitor.summary(client.stats(), client.rate_hz())).c_str());
                else
                    std::fprintf(stderr, "\rwaiting for the trigger's start");
            }
        }
    } catch (const Error&) {
        companion_error = std::current_exception();
    }
    if (options.on_end) options.on_end();
    client.stop();
    if (!companion_error && count == 0 && !client.failure().empty())
        throw Error(options.command + ": cannot reach the feed " + client.failure());
    if (companion_error) {
        try {
            if (recorder) recorder->close();
        } catch (const Error&) {
            // The first error is the one to report.
        }
        std::rethrow_exception(companion_error);
    }
    // Frames still queued in the client were received: keep them (unless a frame limit says no,
    // or the take never started).
    while (recording && !stop_command && !raw_failed() && (options.frames == 0 || count < options.frames)) {
        auto f = client.next();
        if (!f) break;
        take(*f);
    }
    if (recorder) recorder->close();
    if (options.progress) std::fprintf(stderr, "\n");
    FeedRecordSummary s;
    s.feed = monitor.summary(client.stats(), client.rate_hz());
    if (recorder) s.file = recorder->stats();
    s.first_receive_s = first_receive_s;
    s.first_frame_time_s = first_frame_time.time_s();
    s.started = recording;
    s.stopped_by_command = stop_command;
    s.marks = marks;
    s.frames_lost = static_cast<std::int64_t>(s.feed.client.queue_overflows);
    if (raw) {
        s.raw = true;
        s.raw_records = raw->records();
        s.raw_failures = raw->failures();
        s.raw_error = raw->error();
    }
    return s;
}

std::string lost_frames_warning(std::int64_t frames_lost, int queue_frames) {
    if (frames_lost <= 0) return "";
    return std::to_string(frames_lost) + (frames_lost == 1 ? " frame" : " frames") +
           " lost: the recording fell behind the feed (queue of " + std::to_string(queue_frames) + " frames full)";
}

std::vector<TimedPacket> session_frame_packets(const SessionLog& log, std::int64_t* malformed) {
    std::vector<TimedPacket> out;
    wire::ServerPacket p;
    for (const auto& r : log.records) {
        if (r.kind != LogRecordKind::Packet) continue;
        const auto st = wire::decode_server_packet(r.bytes.data(), r.bytes.size(), p);
        if (!st.ok()) {
            ++*malformed;
            continue;
        }
        if (!p.frame_id) continue;  // ObjectEnums, ping echoes
        out.push_back({r.time_s, r.bytes});
    }
    return out;
}

SessionConvertSummary convert_session_log(const SessionLog& log, const std::filesystem::path& out,
                                          const std::string& name) {
    SessionConvertSummary s;
    FrameAssembler assembler;
    Recorder recorder(out);
    wire::ServerPacket p;
    MarkerFrame f;
    bool reconnected = false, any = false;
    std::int64_t last = -1;
    for (const auto& r : log.records) {
        if (r.kind == LogRecordKind::Connected) {
            reconnected = any;
            continue;
        }
        if (r.kind != LogRecordKind::Packet) continue;
        if (!wire::decode_server_packet(r.bytes.data(), r.bytes.size(), p).ok()) {
            ++s.malformed_packets;
            continue;
        }
        if (!assembler.assemble(p, r.time_s, f)) continue;
        // As the live client does: lower numbers right after a reconnect are a restarted source.
        const bool restart = reconnected && last >= 0 && f.index < last;
        if (f.index != last) reconnected = false;
        recorder.append(f, assembler.layout(), assembler.rate_hz(), restart);
        last = restart ? f.index : std::max(last, f.index);
        any = true;
    }
    if (!any) throw FormatError(name, "the session log holds no frame packets");
    recorder.close();
    s.file = recorder.stats();
    s.markers = assembler.layout().size();
    s.rate_hz = assembler.rate_hz();
    return s;
}

}  // namespace mofrag::capture
