#include <chrono>
#include <deque>

#include "app/view_adapter.h"
#include "clean/pipeline.h"
#include "capture/vicon_client.h"
#include "core/clock.h"
#include "core/error.h"

namespace mofrag::app {

FeedRunner::FeedRunner(Options options, Publish publish)
    : options_(std::move(options)), publish_(std::move(publish)), record_(options_.record_dir, options_.record_path) {}

FeedRunner::~FeedRunner() { stop(); }

void FeedRunner::start() { thread_ = std::thread([this] { run(); }); }

void FeedRunner::stop() {
    stop_ = true;
    if (thread_.joinable()) thread_.join();
}

std::string FeedRunner::recorded_path() const {
    std::lock_guard lock(mutex_);
    return recorded_;
}

std::vector<double> FeedRunner::latencies_ms() const {
    std::lock_guard lock(mutex_);
    return latencies_;
}

void FeedRunner::run() {
    SteadyClock clock;
    capture::ClientOptions co;
    co.host = options_.host;
    co.port = options_.port;
    co.clock = &clock;
    co.next_timeout_s = 0.1;
    std::string last_log;
    std::mutex log_mutex;
    co.log = [&](const std::string& line) {
        std::lock_guard lock(log_mutex);
        last_log = line;
    };
    capture::ViconClient client(co);
    client.start();
    std::string source = "feed ";  // appended piecewise: operator+ chains trip a GCC 12 -Wrestrict false positive
    source.append(options_.host).append(":").append(std::to_string(options_.port));
    while (!stop_ && !client.wait_ready(0.2)) {
    }
    if (stop_) return;
    // The first frame fixes the layout the face and the pipeline are built for.
    std::optional<MarkerFrame> first;
    while (!stop_ && !first) first = client.next();
    if (!first) return;
    MarkerLayout layout = client.layout();
    clean::PipelineOptions po;
    clean::Pipeline pipeline(layout, po, &clock);
    std::unique_ptr<FaceDriver> face;
    std::string face_note;
    if (options_.rig != "none") {
        try {
            face = FaceDriver::make(sim::rig_from_spec(options_.rig), layout, options_.method, &face_note);
        } catch (const std::exception& e) {
            face_note = e.what();
        }
    }
    ViewStateBuilder builder(layout, face.get());
    // Frames queued while the face was being set up are processed but left out of the
    // latency figures: they measure the set-up, not the live path.
    const double ready_s = clock.now_s();
    std::shared_ptr<const viewer::ViewState> last;
    double last_publish = -1;
    std::deque<double> window;  // receive times of the last second, for the rate
    std::deque<double> lat_window;
    std::optional<MarkerFrame> pending = std::move(first);
    const std::uint64_t connects0 = 1;
    while (!stop_) {
        std::optional<MarkerFrame> f = pending ? std::move(pending) : client.next();
        pending.reset();
        const double now = clock.now_s();
        if (!f) {
            if (client.finished()) break;
            if (last && last->feed.connected != client.connected()) {  // show the drop while it lasts
                auto v = std::make_shared<viewer::ViewState>(*last);
                v->feed.connected = client.connected();
                v->status = client.connected() ? "" : "feed lost, reconnecting";
                last = v;
                publish_(v);
            }
            continue;
        }
        if (f->size() > layout.size()) f->P.conservativeResize(layout.size(), 3);
        if (static_cast<int>(f->state.size()) > layout.size()) f->state.resize(static_cast<size_t>(layout.size()));
        if (f->size() < layout.size()) {  // a shrunk frame: pad as occluded
            MarkerFrame g(layout.size());
            g.index = f->index;
            g.source_time_s = f->source_time_s;
            g.receive_time_s = f->receive_time_s;
            for (int i = 0; i < f->size(); ++i) g.set(i, f->P.row(i).transpose(), f->state[static_cast<size_t>(i)]);
            f = std::move(g);
        }
        const clean::PipelineFrame& pf = pipeline.process(*f);
        processed_.fetch_add(1);
        try {
            record_.on_frame(pf.raw, layout, client.rate_hz());
        } catch (const std::exception&) {
            record_.request(false);
            record_.close();
        }
        window.push_back(now);
        while (!window.empty() && window.front() < now - 1.0) window.pop_front();
        if (last_publish >= 0 && now - last_publish < 1.0 / options_.max_publish_hz) continue;
        last_publish = now;
        const auto t_build = std::chrono::steady_clock::now();
        auto v = builder.build(pf.filtered);
        build_us_.fetch_add(std::chrono::duration_cast<std::chrono::microseconds>(std::chrono::steady_clock::now() - t_build).count());
        builds_.fetch_add(1);
        v->innovation.resize(static_cast<size_t>(layout.size()));
        for (int i = 0; i < layout.size(); ++i)
            v->innovation[static_cast<size_t>(i)] = i < pf.innovation_sigmas.size() ? pf.innovation_sigmas[i] : 0.f;
        v->rigid_residual_mm = pf.rigid_rms_mm;
        capture::ClientStats cs = client.stats();
        v->feed.source = source;
        v->feed.live = true;
        v->feed.connected = client.connected();
        v->feed.nominal_rate_hz = client.rate_hz();
        v->feed.rate_hz = window.size() > 1 ? static_cast<double>(window.size() - 1) / (window.back() - window.front() + 1e-9) : 0;
        v->feed.received = static_cast<std::int64_t>(cs.frames);
        v->feed.dropped = static_cast<std::int64_t>(cs.dropped);
        v->feed.reconnects = cs.connects > connects0 ? static_cast<std::int64_t>(cs.connects - connects0) : 0;
        const double latency_ms = (clock.now_s() - f->receive_time_s) * 1e3;
        const bool live = f->receive_time_s >= ready_s;
        if (live || lat_window.empty()) lat_window.push_back(latency_ms);
        if (lat_window.size() > 120) lat_window.pop_front();
        double sum = 0, mx = 0;
        for (double l : lat_window) {
            sum += l;
            mx = std::max(mx, l);
        }
        v->feed.latency_ms = sum / static_cast<double>(lat_window.size());
        v->feed.latency_max_ms = mx;
        v->recording = record_.recording();
        v->record_path = record_.path();
        v->recorded_frames = record_.frames();
        if (!face && !face_note.empty()) v->status = "markers only: " + face_note;
        {
            std::lock_guard lock(mutex_);
            if (live) latencies_.push_back(latency_ms);
            if (!record_.path().empty()) recorded_ = record_.path();
        }
        last = v;
        publish_(v);
    }
    record_.close();
    client.stop();
}

}  // namespace mofrag::app
