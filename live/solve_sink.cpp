#include "live/solve_sink.h"

#include <algorithm>
#include <chrono>

#include "bind/binding_file.h"
#include "core/error.h"
#include "live/offline.h"
#include "replay/live_link_csv.h"
#include "replay/take_io.h"
#include "solve/weights_json.h"

namespace mofrag::live {

SolveSink::SolveSink(std::shared_ptr<const solve::Rig> rig, const solve::SolverOptions& options, Deliver deliver)
    : rig_(std::move(rig)), options_(options), deliver_(std::move(deliver)) {}

SolveSink::~SolveSink() = default;

void SolveSink::set_rest(const Eigen::Isometry3d& rest) {
    rest_ = rest;
    if (solver_) solver_->set_rest(rest);
}

void SolveSink::begin(const Engine& engine) {
    if (!rig_) throw UsageError("solve: no rig");
    if (!engine.face()) throw UsageError("solve: the live path has no face binding to place the markers on the rig");
    const deform::FaceBinding& b = engine.face()->binding();
    if (!b.has_jig_rest())
        throw UsageError("solve: the face binding (" + b.name +
                         ") has no head band at rest in mesh space, so head space is not the rig's space");
    solver_ = std::make_unique<solve::Solver>(*rig_, b, engine.layout(), options_);
    if (rest_) solver_->set_rest(*rest_);
    frames_ = invalid_ = solved_ = 0;
    solve_s_ = max_solve_s_ = 0;
}

void SolveSink::frame(const EngineFrame& f) noexcept {
    if (!solver_ || !f.pipeline) return;
    ++frames_;
    const clean::PipelineFrame& p = *f.pipeline;
    if (p.pose_status == clean::PoseStatus::None) {
        // Markers are still in capture space: nothing to solve, the last weights stand.
        weights_.frame = p.raw.index;
        weights_.time_s = p.raw.source_time_s;
        weights_.valid = false;
        ++invalid_;
    } else {
        const auto t0 = std::chrono::steady_clock::now();
        solver_->solve(p.stabilized, p.head_pose, &weights_);
        const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        solve_s_ += s;
        max_solve_s_ = std::max(max_solve_s_, s);
        ++solved_;
        if (!weights_.valid) ++invalid_;
    }
    if (deliver_) deliver_(weights_);
}

EngineOptions solve_engine_options() {
    // Raw capture-space markers stabilised on the jig (head space = mesh space from the
    // binding's jig rest), as `deform --binding` runs. The face is built only to seed head
    // space and is never deformed, so the cheapest deformer will do.
    EngineOptions o = clean_input_options();
    o.pipeline.stabilize = true;
    o.pipeline.auto_stable_count = 0;
    o.method = deform::Method::Linear;
    o.face_every_frame = false;
    return o;
}

SolveSummary solve_take(const SolveJob& job) {
    const std::string ext = job.out.extension().string();
    if (ext != ".csv" && ext != ".json")
        throw UsageError("--out must be a .csv (Live Link Face) or .json file, not '" + job.out.string() + "'");
    std::string why;
    if (!job.options.valid(&why)) throw UsageError(why);
    const bind::Binding b = bind::read_binding(job.binding);
    auto face = std::make_shared<const deform::FaceBinding>(bind::face_binding(b, job.binding.string()));
    Take take = replay::read_take(job.take);
    if (take.frames.empty()) throw FormatError(job.take, "take has no frames");
    bind::check_take_markers(b, take.layout, job.take.string(), job.binding.string());
    auto rig = job.loaded_rig ? job.loaded_rig
                              : std::make_shared<const solve::Rig>(solve::read_rig(job.rig, b.mesh_units_mm));
    solve::SolverOptions so = job.options;
    so.axes = solve::head_axes(b.up_axis);

    SolveSummary sum;
    sum.rate_hz = take.rate_hz;
    sum.rig_shapes = rig->shape_count();
    sum.ignored = rig->ignored;
    sum.rest_frame = std::clamp<std::int64_t>(b.neutral_frame, 0, take.frame_count() - 1);
    const EngineOptions o = solve_engine_options();
    ManualClock clock;
    // The rest pose: the head at the binding's neutral frame, as the chain sees it.
    Eigen::Isometry3d rest = Eigen::Isometry3d::Identity();
    {
        Engine first(take.layout, take.rate_hz, o, face, &clock);
        for (std::int64_t k = 0; k <= sum.rest_frame; ++k) {
            const EngineFrame& f = first.process(take.frames[static_cast<size_t>(k)]);
            if (f.pipeline->pose_status != clean::PoseStatus::None) rest = f.pipeline->head_pose;
        }
    }
    Engine engine(take.layout, take.rate_hz, o, face, &clock);
    sum.weights.reserve(static_cast<size_t>(take.frame_count()));
    SolveSink sink(rig, so, [&](const FaceWeights& w) { sum.weights.push_back(w); });
    sink.set_rest(rest);
    engine.add_sink(&sink);
    sink.begin(engine);
    const std::int64_t n = take.frame_count();
    for (std::int64_t k = 0; k < n; ++k) {
        engine.process(take.frames[static_cast<size_t>(k)]);
        if (job.progress && (k % 256 == 0 || k + 1 == n)) job.progress(k + 1, n);
    }
    sink.end();
    sum.frames = sink.frames();
    sum.invalid_frames = sink.invalid_frames();
    sum.mean_solve_us = sink.mean_solve_us();
    sum.max_solve_us = sink.max_solve_us();
    sum.markers = sink.solver()->matched_markers();
    for (int s : sink.solver()->active_shapes()) sum.active.emplace_back(kArkitShapeNames[static_cast<size_t>(s)]);
    if (ext == ".csv")
        replay::write_live_link_csv(job.out, sum.weights, take.rate_hz);
    else
        solve::write_weights_json(job.out, sum.weights, take.rate_hz);
    return sum;
}

}  // namespace mofrag::live
