#include "live/puppet.h"

#include <memory>

#include "bind/binding_file.h"
#include "core/error.h"
#include "live/engine.h"
#include "live/solve_sink.h"
#include "live/sources.h"
#include "solve/rig.h"

namespace mofrag::live {

PuppetRig load_puppet_rig(const std::filesystem::path& binding, const std::filesystem::path& rig,
                          const solve::SolverOptions& options) {
    std::string why;
    if (!options.valid(&why)) throw UsageError(why);
    PuppetRig r;
    r.binding = bind::read_binding(binding);
    r.face = std::make_shared<const deform::FaceBinding>(bind::face_binding(r.binding, binding.string()));
    r.rig = std::make_shared<const solve::Rig>(solve::read_rig(rig, r.binding.mesh_units_mm));
    r.options = options;
    r.options.axes = solve::head_axes(r.binding.up_axis);
    return r;
}

std::unique_ptr<SolveSink> puppet_sink(const PuppetRig& rig, std::vector<stream::FaceOutput*> outputs) {
    return std::make_unique<SolveSink>(rig.rig, rig.options, [outputs = std::move(outputs)](const FaceWeights& w) {
        for (auto* o : outputs) o->send(w);
    });
}

PuppetSummary run_puppet(const PuppetJob& job) {
    if (job.host.empty() || job.port <= 0 || job.port > 65535) throw UsageError("--feed must be HOST[:PORT] with a port in 1..65535");
    if (job.outputs.empty()) throw UsageError("give --live-link HOST:PORT, --osc HOST:PORT or both");
    if (job.seconds < 0 || job.max_frames < 0) throw UsageError("--seconds and --frames must be >= 0");
    const PuppetRig rig = load_puppet_rig(job.binding, job.rig, job.options);

    PuppetSummary sum;
    sum.feed = job.host + ":" + std::to_string(job.port);
    SteadyClock clock;
    auto client = open_feed(job.host, job.port, &clock, nullptr, job.log, job.feed_timeout_s);
    while (!client->wait_ready(0.2)) {
        if (job.stop && job.stop()) return sum;
        if (client->finished()) {
            const std::string f = client->failure();
            throw Error(f.empty() ? sum.feed + ": the feed ended before its first frame" : f);
        }
    }
    std::optional<MarkerFrame> frame;
    while (!frame) {
        if (job.stop && job.stop()) return sum;
        frame = client->next();
        if (!frame && client->finished()) throw Error(sum.feed + ": the feed ended before its first frame");
    }
    bind::check_take_markers(rig.binding, client->layout(), "feed " + sum.feed, job.binding.string());
    sum.feed_rate_hz = client->rate_hz();
    Engine engine(client->layout(), client->rate_hz(), solve_engine_options(), rig.face, &clock);
    stream::LatencyHistogram latency;
    const std::unique_ptr<SolveSink> solve = puppet_sink(rig, job.outputs);
    SolveSink& sink = *solve;
    engine.add_sink(&sink);
    sink.begin(engine);
    const double t0 = clock.now_s();
    while (frame) {
        engine.process(*frame);
        latency.add(clock.now_s() - frame->receive_time_s);
        ++sum.frames;
        if (job.max_frames > 0 && sum.frames >= job.max_frames) break;
        if (job.seconds > 0 && clock.now_s() - t0 >= job.seconds) break;
        if (job.stop && job.stop()) break;
        frame = client->next();
        while (!frame && !client->finished()) {
            if (job.stop && job.stop()) break;
            frame = client->next();
        }
        if (!frame) sum.feed_ended = client->finished() && client->failure().empty();
    }
    sum.seconds = clock.now_s() - t0;
    sum.invalid_frames = sink.invalid_frames();
    sum.mean_solve_us = sink.mean_solve_us();
    sum.max_solve_us = sink.max_solve_us();
    sum.latency = latency.summary();
    sum.dropped = static_cast<std::int64_t>(client->stats().dropped);
    if (sink.solver()) {
        sum.markers = sink.solver()->matched_markers();
        sum.active_shapes = static_cast<int>(sink.solver()->active_shapes().size());
    }
    client->stop();
    return sum;
}

}  // namespace mofrag::live
