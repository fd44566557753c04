#include "live/engine.h"

#include "core/error.h"

namespace mofrag::live {

bool EngineOptions::valid(std::string* why) const {
    if (!pipeline.valid(why)) return false;
    if (!deform.valid(why)) return false;
    if (max_frames < 0) {
        if (why) *why = "engine: max_frames must be >= 0";
        return false;
    }
    return true;
}

MarkerLayout with_groups(MarkerLayout layout, const MarkerLayout& known) {
    for (int i = 0; i < layout.size(); ++i) {
        if (layout[i].group != MarkerGroup::Other) continue;
        if (const auto k = known.index_of(layout[i].name)) layout[i].group = known[*k].group;
    }
    return layout;
}

Engine::Engine(const MarkerLayout& layout, double rate_hz, const EngineOptions& options,
               std::shared_ptr<const deform::FaceBinding> face, const Clock* clock)
    : layout_(layout), rate_hz_(rate_hz), options_(options), clock_(clock ? clock : &own_clock_) {
    std::string why;
    if (!options_.valid(&why)) throw UsageError(why);
    if (layout_.empty()) throw UsageError("live: the source has no markers");
    // A feed names its markers only: the groups come from the user's layout, else the face's.
    if (options_.groups) layout_ = with_groups(layout_, *options_.groups);
    if (face) layout_ = with_groups(with_groups(layout_, face->face), face->jig);
    clean::PipelineOptions po = options_.pipeline;
    po.realtime = false;  // sources pace themselves
    po.max_frames = 0;
    if (rate_hz_ > 0 && !(po.kalman.default_dt_s > 0)) po.kalman.default_dt_s = 1.0 / rate_hz_;
    pipeline_ = std::make_unique<clean::Pipeline>(layout_, po, clock_);
    if (face) face_ = std::make_unique<Face>(std::move(face), layout_, options_.method, options_.deform);
    conformed_ = MarkerFrame(layout_.size());
    seed_head_space();
    frame_.V = face_ ? &face_->vertices() : nullptr;
}

Engine::~Engine() = default;

void Engine::seed_head_space() {
    // Head space is mesh space: the jig's rest positions in mesh space are the reference of
    // the rigid fit, so stabilised markers are already where the mesh expects them.
    if (!face_ || !options_.pipeline.stabilize) return;
    const deform::FaceBinding& b = face_->binding();
    if (!b.has_jig_rest()) return;
    Positions ref = Positions::Zero(layout_.size(), 3);
    std::vector<SampleState> state(static_cast<size_t>(layout_.size()), SampleState::Occluded);
    int known = 0;
    for (int k = 0; k < b.jig.size(); ++k) {
        const auto row = layout_.index_of(b.jig[k].name);
        if (!row) continue;
        ref.row(*row) = b.jig_rest.row(k);
        state[static_cast<size_t>(*row)] = SampleState::Measured;
        ++known;
    }
    if (known >= 3) pipeline_->set_reference(ref, state);
}

void Engine::add_sink(Sink* sink) {
    if (sink) sinks_.push_back(sink);
}

void Engine::reset() noexcept { pipeline_->reset(); }

const EngineFrame& Engine::process(const MarkerFrame& in) noexcept {
    const double t0 = clock_->now_s();
    const MarkerFrame* src = &in;
    if (in.size() != layout_.size() || static_cast<int>(in.state.size()) != layout_.size()) {
        // A grown feed is cut to the layout the engine was built for, a shrunk one padded.
        ++resized_;
        MarkerFrame& c = conformed_;
        const int n = std::min({in.size(), static_cast<int>(in.state.size()), layout_.size()});
        for (int i = 0; i < layout_.size(); ++i) {
            if (i < n) {
                c.P.row(i) = in.P.row(i);
                c.state[static_cast<size_t>(i)] = in.state[static_cast<size_t>(i)];
                c.residual[i] = i < in.residual.size() ? in.residual[i] : 0.0f;
            } else {
                c.state[static_cast<size_t>(i)] = SampleState::Occluded;
                c.residual[i] = 0;
            }
        }
        c.index = in.index;
        c.source_time_s = in.source_time_s;
        c.receive_time_s = in.receive_time_s;
        c.timecode = in.timecode;
        src = &c;
    }
    EngineFrame& f = frame_;
    f.times.queue_s = t0 - in.receive_time_s;
    const clean::PipelineFrame& pf = pipeline_->process(*src);
    const double t1 = clock_->now_s();
    f.times.pipeline_s = t1 - t0;
    f.pipeline = &pf;
    f.sequence = pf.sequence;
    f.mesh_pose = pf.pose_status == clean::PoseStatus::None ? Eigen::Isometry3d::Identity() : pf.head_pose;
    f.face_updated = false;
    f.times.face_s = 0;
    if (face_) {
        bool want = options_.face_every_frame;
        for (size_t k = 0; k < sinks_.size() && !want; ++k) want = sinks_[k]->needs_face(f);
        if (want) {
            face_->drive(pf.stabilized);
            f.face_updated = true;
            f.times.face_s = clock_->now_s() - t1;
        }
    }
    f.times.total_s = clock_->now_s() - in.receive_time_s;
    for (Sink* s : sinks_) s->frame(f);
    return f;
}

RunSummary Engine::run(FrameSource& source) {
    RunSummary sum;
    stop_.store(false);
    for (Sink* s : sinks_) s->begin(*this);
    double first = 0;
    bool started = false;
    while (!stop_.load()) {
        if (options_.max_frames > 0 && sum.frames >= options_.max_frames) break;
        std::optional<MarkerFrame> in = source.next();
        if (!in) {
            if (source.finished()) break;
            continue;  // a live timeout or a paced source not yet due
        }
        if (!started) {
            first = clock_->now_s();
            started = true;
        }
        process(*in);
        ++sum.frames;
    }
    sum.stopped = stop_.load();
    sum.seconds = started ? clock_->now_s() - first : 0;
    for (Sink* s : sinks_) s->end();
    return sum;
}

}  // namespace mofrag::live
