#include "check/run.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <fstream>
#include <thread>

#include "capture/feed_record.h"
#include "capture/session_log.h"
#include "capture/vicon_client.h"
#include "capture/vicon_server.h"
#include "core/error.h"
#include "live/faces.h"
#include "live/sinks.h"
#include "replay/c3d.h"
#include "replay/layout_json.h"
#include "replay/obj.h"
#include "replay/take_io.h"

namespace fs = std::filesystem;

namespace mofrag::check {

namespace {

// A served frame rate high enough that no frame waits for its due time: an unpaced feed.
constexpr double kUnpacedRateHz = 1e9;

bool is_session_log(const fs::path& p) {
    std::string e = p.extension().string();
    std::transform(e.begin(), e.end(), e.begin(), [](unsigned char ch) { return static_cast<char>(std::tolower(ch)); });
    return e == ".mfl";
}

// The source as a feed script, with the frame count and (for takes) the layout it knows.
struct Served {
    std::unique_ptr<capture::FeedScript> script;
    std::int64_t frames = 0;
    std::optional<MarkerLayout> layout;  // a take's own markers and groups
};

Served serve_source(const Case& c, Speed speed) {
    Served s;
    if (!fs::exists(c.source)) throw IoError(c.source, "no such file (the case's source)");
    if (is_session_log(c.source)) {
        if (!c.frames.whole())
            throw UsageError("case " + c.name + ": 'frames' needs a take (.c3d or .trc) as its source, not a session log");
        capture::SessionLogReadOptions ro;
        ro.resync = true;  // as `replay` does: a damaged stretch costs its own records only
        const capture::SessionLog log = capture::read_session_log(c.source, ro);
        std::int64_t bad = 0;
        std::vector<capture::TimedPacket> packets = capture::session_frame_packets(log, &bad);
        if (packets.empty()) throw FormatError(c.source, "the session log holds no frame packets");
        if (speed == Speed::Max)
            for (auto& p : packets) p.time_s = 0;  // all due at once
        s.frames = static_cast<std::int64_t>(packets.size());
        s.script = capture::packet_script(std::move(packets));
    } else {
        Take take = replay::read_take(c.source);
        if (take.frame_count() == 0) throw FormatError(c.source, "the take has no frames");
        take = replay::cut_take(std::move(take), c.frames, "case " + c.name + ": 'frames'");
        s.frames = take.frame_count();
        s.layout = take.layout;
        const double rate = take.rate_hz;
        s.script = capture::take_script(std::move(take), "check", speed == Speed::Max ? kUnpacedRateHz : 0, rate);
    }
    return s;
}

// The pending first frame, then the client's.
class FirstThen final : public FrameSource {
public:
    FirstThen(capture::ViconClient& client, MarkerFrame first) : client_(client), first_(std::move(first)) {}
    const MarkerLayout& layout() const override { return client_.layout(); }
    double rate_hz() const override { return client_.rate_hz(); }
    std::optional<MarkerFrame> next() override {
        if (first_) {
            std::optional<MarkerFrame> f = std::move(first_);
            first_.reset();
            return f;
        }
        return client_.next();
    }
    bool finished() const override { return !first_ && client_.finished(); }

private:
    capture::ViconClient& client_;
    std::optional<MarkerFrame> first_;
};

// Keeps the stabilised frames (head space).
class MarkerCollect final : public live::Sink {
public:
    explicit MarkerCollect(std::int64_t expected) { frames.reserve(static_cast<size_t>(std::max<std::int64_t>(expected, 0))); }
    void frame(const live::EngineFrame& f) noexcept override {
        try {
            frames.push_back(f.pipeline->stabilized);
        } catch (...) {
            failed = true;  // out of memory: reported after the run
        }
    }
    std::vector<MarkerFrame> frames;
    bool failed = false;
};

// Chain + face time per frame (the receive → process queue is left out: unpaced, it is the
// backlog of the whole take, not the live path's latency).
class ProcessTime final : public live::Sink {
public:
    void frame(const live::EngineFrame& f) noexcept override { h.add(f.times.pipeline_s + f.times.face_s); }
    live::LatencyHistogram h;
};

std::vector<int> rows_of(const std::vector<std::string>& names, const MarkerLayout& layout, const Case& c,
                         const char* what) {
    std::vector<int> rows;
    for (const auto& n : names) {
        auto i = layout.index_of(n);
        if (!i) throw UsageError("case " + c.name + ": " + what + " marker '" + n + "' is not in " + c.source.string());
        rows.push_back(*i);
    }
    return rows;
}

nlohmann::json frame_ranges(const std::vector<MarkerFrame>& frames) {
    nlohmann::json r = nlohmann::json::array();
    for (size_t i = 0; i < frames.size();) {
        size_t j = i;
        while (j + 1 < frames.size() && frames[j + 1].index == frames[j].index + 1) ++j;
        r.push_back({frames[i].index, frames[j].index});
        i = j + 1;
    }
    return r;
}

}  // namespace

std::optional<Speed> speed_from_name(const std::string& name) {
    if (name == "max") return Speed::Max;
    if (name == "realtime") return Speed::Realtime;
    return std::nullopt;
}

CaseOutputs run_case(const Case& c, Speed speed, const fs::path& dir) {
    const auto t_start = std::chrono::steady_clock::now();
    Served served = serve_source(c, speed);
    std::shared_ptr<const deform::FaceBinding> face;
    if (c.face.any()) face = live::load_face(c.face.rig, c.face.mesh, c.face.layout, c.face.binding);
    std::optional<MarkerLayout> groups;
    if (c.groups) groups = replay::read_layout_json(*c.groups);
    else if (served.layout) groups = served.layout;  // the groups the take file knows

    // A symlink in place of the output folder or of one of its files is removed (the link
    // itself), not written through: the outputs stay inside the output folder.
    std::error_code ec;
    if (fs::is_symlink(fs::symlink_status(dir, ec)) && !fs::remove(dir, ec))
        throw IoError(dir, "cannot remove the symlink in place of the output folder: " + ec.message());
    fs::create_directories(dir, ec);
    if (ec) throw IoError(dir, "cannot create the output folder: " + ec.message());
    for (const char* name : {"markers.c3d", "stats.json", "face.pc2", "face.obj"}) {
        const fs::path p = dir / name;
        if (fs::is_symlink(fs::symlink_status(p, ec)) && !fs::remove(p, ec))
            throw IoError(p, "cannot remove the symlink in the output folder: " + ec.message());
    }

    capture::ServerOptions so;
    so.host = "127.0.0.1";
    so.port = 0;
    so.loop = false;
    so.wait_client = true;  // frame 0 goes to the check's client, whenever it connects
    so.drop_probability = c.faults.drop_probability;
    so.jitter_ms = c.faults.jitter_ms;
    so.disconnect_every_s = c.faults.disconnect_every_s;
    so.seed = c.faults.seed;
    // The whole take may queue for the client when unpaced: nothing is lost to the bound.
    so.queue_frames = static_cast<int>(std::clamp<std::int64_t>(served.frames + 64, 16, 100000));
    so.idle_timeout_s = 0;
    so.log = [](const std::string&) {};
    capture::ViconServer server(std::move(served.script), so);
    server.start();

    capture::ClientOptions co;
    co.host = "127.0.0.1";
    co.port = server.port();
    co.mode = capture::StreamMode::ServerPush;
    co.reconnect = true;
    co.next_timeout_s = 0.05;
    co.queue_frames = static_cast<int>(std::min<std::int64_t>(served.frames + 1024, 1 << 24));
    co.log = [](const std::string&) {};
    capture::ViconClient client(co);
    client.start();
    if (!client.wait_ready(10)) throw Error("case " + c.name + ": the loopback feed gave no frame within 10 s");
    std::optional<MarkerFrame> first;
    for (int i = 0; i < 200 && !first; ++i) first = client.next();
    if (!first) throw Error("case " + c.name + ": the loopback feed gave no frame within 10 s");

    live::EngineOptions eo = c.engine;
    const MarkerLayout& layout = client.layout();
    if (!c.jig.empty()) eo.pipeline.rigid.jig = rows_of(c.jig, layout, c, "jig");
    if (!c.stable.empty()) eo.pipeline.rigid.stable = rows_of(c.stable, layout, c, "stable");
    if (groups) eo.groups = groups;
    SteadyClock clock;
    CaseOutputs out;
    out.dir = dir;
    out.rate_hz = client.rate_hz();
    std::unique_ptr<live::Engine> engine = live::make_engine(layout, out.rate_hz, eo, face, &clock, &out.face_note);

    out.markers = dir / "markers.c3d";
    out.stats = dir / "stats.json";
    live::StatsSink stats;
    MarkerCollect markers(served.frames);
    ProcessTime process;
    std::unique_ptr<live::Pc2Sink> pc2;
    engine->add_sink(&stats);
    engine->add_sink(&markers);
    engine->add_sink(&process);
    if (engine->face()) {
        out.mesh = dir / "face.pc2";
        pc2 = std::make_unique<live::Pc2Sink>(out.mesh);
        engine->add_sink(pc2.get());
    }

    // The end of the feed: the server has sent its last frame and the client has taken
    // everything that was written to it (or nothing more came for a second: frames in
    // flight at a forced disconnect are lost).
    std::atomic<bool> done{false};
    std::thread watcher([&] {
        while (!done.load() && !server.wait(0.1)) {
        }
        server.drain(5.0);
        std::uint64_t last = ~0ull;
        auto still = std::chrono::steady_clock::now();
        while (!done.load()) {
            const capture::ClientStats cs = client.stats();
            const std::uint64_t got = cs.frames + cs.duplicates + cs.out_of_order;
            if (got >= server.stats().packets_sent) break;
            if (got != last) {
                last = got;
                still = std::chrono::steady_clock::now();
            } else if (std::chrono::steady_clock::now() - still > std::chrono::seconds(1)) {
                break;
            }
            std::this_thread::sleep_for(std::chrono::milliseconds(5));
        }
        client.stop();
    });
    FirstThen source(client, std::move(*first));
    out.setup_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
    try {
        out.stream_seconds = engine->run(source).seconds;
    } catch (...) {
        done.store(true);
        client.stop();
        watcher.join();
        server.stop();
        throw;
    }
    done.store(true);
    watcher.join();
    server.stop();
    if (markers.failed) throw Error("case " + c.name + ": out of memory keeping the output frames");

    // Stabilised markers: one row per frame number from the first to the last received (rows
    // of frames that never arrived are occluded); numbered as in the source take (the feed's
    // frame number is the file's).
    Take t;
    t.layout = engine->pipeline().layout();
    t.rate_hz = out.rate_hz > 0 ? out.rate_hz : 60;
    t.metadata["source"] = c.source.filename().string();
    t.metadata["tool"] = "mofrag check";
    const auto& fr = markers.frames;
    if (!fr.empty()) {
        const std::int64_t first_id = fr.front().index;
        t.first_frame = std::max<std::int64_t>(1, first_id);
        const std::int64_t rows = fr.back().index - first_id + 1;
        if (rows > 10'000'000) throw Error("case " + c.name + ": frame numbers span more than 10 million frames");
        t.frames.assign(static_cast<size_t>(rows), MarkerFrame(t.layout.size()));
        for (std::int64_t r = 0; r < rows; ++r) {
            t.frames[static_cast<size_t>(r)].index = t.first_frame + r;
            t.frames[static_cast<size_t>(r)].source_time_s = static_cast<double>(first_id + r) / t.rate_hz;
        }
        for (const MarkerFrame& f : fr) {
            MarkerFrame& row = t.frames[static_cast<size_t>(f.index - first_id)];
            const std::int64_t idx = row.index;
            const double ts = row.source_time_s;
            row = f;
            row.index = idx;
            row.source_time_s = ts;
            row.receive_time_s = ts;
        }
    }
    replay::write_c3d(out.markers, t);

    out.report = stats.report();
    out.process_p99_ms = process.h.quantile_ms(0.99);
    nlohmann::json sj = live::to_json(out.report, true);
    sj["check"] = {{"case", c.name},
                   {"source", c.source.filename().string()},
                   {"speed", speed == Speed::Max ? "max" : "realtime"},
                   {"process_p99_ms", out.process_p99_ms},
                   {"frame_ranges", frame_ranges(fr)},
                   {"face_note", out.face_note}};
    {
        std::ofstream f(out.stats);
        f << sj.dump(1) << '\n';
        if (!f) throw IoError(out.stats, "cannot write the run statistics");
    }
    if (engine->face() && face && face->mesh) {
        out.mesh_obj = dir / "face.obj";
        replay::write_obj(out.mesh_obj, *face->mesh);
    }
    out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
    return out;
}

}  // namespace mofrag::check
