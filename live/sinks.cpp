#include "live/sinks.h"

#include <chrono>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <ctime>

#include "capture/recorder.h"
#include "core/error.h"
#include "replay/pc2.h"

namespace mofrag::live {

namespace fs = std::filesystem;

fs::path recording_path(const fs::path& dir) {
    std::time_t now = std::time(nullptr);
    char buf[64];
    std::strftime(buf, sizeof buf, "view_%Y%m%d_%H%M%S.c3d", std::localtime(&now));
    fs::path p = dir / buf;
    for (int k = 2; fs::exists(p); ++k) p = dir / (std::string(buf, std::strlen(buf) - 4) + "_" + std::to_string(k) + ".c3d");
    return p;
}

RecordSink::RecordSink(fs::path dir, std::optional<fs::path> fixed_path, bool on, RecordHooks hooks)
    : dir_(std::move(dir)), fixed_(std::move(fixed_path)), requested_(on), hooks_(std::move(hooks)) {}

RecordSink::~RecordSink() { close(); }

void RecordSink::begin(const Engine& engine) {
    layout_ = &engine.layout();
    rate_hz_ = engine.rate_hz() > 0 ? engine.rate_hz() : 60.0;
}

std::string RecordSink::path() const {
    std::lock_guard lock(mutex_);
    return path_;
}

std::string RecordSink::error() const {
    std::lock_guard lock(mutex_);
    return error_;
}

void RecordSink::close() noexcept {
    if (!recorder_) return;
    try {
        recorder_->close();
    } catch (const std::exception& e) {
        std::lock_guard lock(mutex_);
        error_ = e.what();
    }
    RecordedTake t;
    {
        std::lock_guard lock(mutex_);
        t.path = path_;
        t.error = error_;
    }
    const capture::RecorderStats& st = recorder_->stats();
    t.first_frame = st.first_frame;
    t.frames = st.frames;
    t.rate_hz = st.rate_hz > 0 ? st.rate_hz : rate_hz_;
    t.first_frame_time_s = first_frame_time_.time_s().value_or(0);
    if (!first_frame_time_.time_s()) t.frames = 0;
    recorder_.reset();
    open_.store(false);
    if (hooks_.stopped) {
        try {
            hooks_.stopped(t);
        } catch (const std::exception& e) {
            std::lock_guard lock(mutex_);
            if (error_.empty()) error_ = e.what();
        }
    }
}

void RecordSink::frame(const EngineFrame& f) noexcept {
    if (!layout_) return;
    const bool want = requested_.load();
    try {
        if (want && !recorder_) {
            const fs::path p = fixed_ ? *fixed_ : recording_path(dir_);
            if (p.has_parent_path()) fs::create_directories(p.parent_path());
            recorder_ = std::make_unique<capture::Recorder>(p);
            {
                std::lock_guard lock(mutex_);
                path_ = p.string();
                error_.clear();
            }
            first_frame_time_.reset();
            frames_.store(0);
            marks_.store(0);
            marks_requested_.store(0);
            open_.store(true);
        } else if (!want && recorder_) {
            close();
            return;
        }
        if (recorder_) {
            if (frames_.load() == 0 && hooks_.started) {
                try {
                    hooks_.started(fs::path(path()));
                } catch (const std::exception& e) {
                    std::lock_guard lock(mutex_);
                    error_ = e.what();  // the take goes on without its companion
                }
            }
            recorder_->append(f.pipeline->raw, *layout_, rate_hz_);
            first_frame_time_.add(f.pipeline->raw.index, f.pipeline->raw.receive_time_s, rate_hz_);
            frames_.fetch_add(1);
            for (int m = marks_requested_.exchange(0); m > 0; --m)
                if (recorder_->mark() >= 0) marks_.fetch_add(1);
        } else {
            marks_requested_.store(0);  // not recording: a mark has nothing to go into
        }
    } catch (const std::exception& e) {
        {
            std::lock_guard lock(mutex_);
            error_ = e.what();
        }
        requested_.store(false);
        close();
    }
}

void RecordSink::end() { close(); }

Pc2Sink::Pc2Sink(fs::path path, float start_frame, float sample_rate, Pc2Output output)
    : path_(std::move(path)), start_frame_(start_frame), sample_rate_(sample_rate), output_(std::move(output)) {}

Pc2Sink::~Pc2Sink() = default;

void Pc2Sink::begin(const Engine& engine) {
    if (!engine.face()) throw UsageError(path_.string() + ": a point cache needs a face to deform");
    const int n = engine.face()->binding().mesh->vertex_count();
    if (path_.has_parent_path()) {
        std::error_code ec;
        fs::create_directories(path_.parent_path(), ec);
        if (ec) throw IoError(path_.parent_path(), "cannot create the folder: " + ec.message());
    }
    if (!(output_.mm_per_unit > 0)) throw UsageError(path_.string() + ": the point cache's units must be a positive number of mm");
    writer_ = std::make_unique<replay::Pc2Writer>(path_, n, start_frame_, sample_rate_);
    frames_ = failed_ = 0;
    scaled_.resize(n, 3);
    first_pose_.reset();
    head_.reset();
    if (!output_.head_csv.empty()) {
        head_ = std::make_unique<std::ofstream>(output_.head_csv, std::ios::trunc);
        if (!*head_) throw IoError(output_.head_csv, "cannot open for writing");
        *head_ << "sample,frame,qx,qy,qz,qw,tx,ty,tz\n";
    }
}

void Pc2Sink::frame(const EngineFrame& f) noexcept {
    if (!writer_ || !f.V) return;
    try {
        if (!first_pose_) first_pose_ = f.mesh_pose;
        const Eigen::Isometry3d head = first_pose_->inverse() * f.mesh_pose;
        const double k = 1.0 / output_.mm_per_unit;
        if (output_.with_head) {
            scaled_.noalias() = (*f.V) * (k * head.linear().transpose());
            scaled_.rowwise() += (k * head.translation()).transpose();
            writer_->write(scaled_);
        } else if (k != 1.0) {
            scaled_.noalias() = k * (*f.V);
            writer_->write(scaled_);
        } else {
            writer_->write(*f.V);
        }
        if (head_) {
            const Eigen::Quaterniond q(head.linear());
            const Eigen::Vector3d t = k * head.translation();
            char line[256];
            std::snprintf(line, sizeof line, "%lld,%lld,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g\n", static_cast<long long>(frames_),
                          static_cast<long long>(f.pipeline ? f.pipeline->raw.index : frames_), q.x(), q.y(), q.z(), q.w(), t.x(),
                          t.y(), t.z());
            *head_ << line;
        }
        ++frames_;
    } catch (const std::exception& e) {
        if (failed_++ == 0) error_ = e.what();
    }
}

void Pc2Sink::end() {
    if (writer_) writer_->close();
    writer_.reset();
    if (head_) {
        head_->flush();
        const bool ok = static_cast<bool>(*head_);
        head_.reset();
        if (!ok) throw IoError(output_.head_csv, "write failed");
    }
    if (failed_ > 0)
        throw IoError(path_, std::to_string(failed_) + " frames could not be written (" + error_ + ")");
}

ViewSink::ViewSink(Publish publish, double max_hz, Decorate decorate)
    : publish_(std::move(publish)), max_hz_(max_hz), decorate_(std::move(decorate)) {}

void ViewSink::begin(const Engine& engine) {
    engine_ = &engine;
    layout_ = std::make_shared<MarkerLayout>(engine.layout());
    const int n = engine.layout().size();
    last_pos_ = Positions::Zero(n, 3);
    occluded_.assign(static_cast<size_t>(n), 0);
    reset_statistics();
    if (engine.face()) {
        mesh_ = engine.face()->binding().mesh;
        triangles_ = std::make_shared<Eigen::MatrixX3i>(engine.face()->control_triangles());
    }
    force_ = true;
}

void ViewSink::reset_statistics() noexcept {
    std::fill(occluded_.begin(), occluded_.end(), 0);
    frames_ = 0;
}

bool ViewSink::needs_face(const EngineFrame&) const noexcept {
    if (!engine_) return false;
    if (force_) return true;
    if (max_hz_ < 0) return false;  // on demand only (force_next)
    if (!(max_hz_ > 0)) return true;
    return engine_->clock().now_s() + 1e-9 >= next_due_;
}

std::shared_ptr<ViewState> ViewSink::build(const EngineFrame& f) {
    const clean::PipelineFrame& p = *f.pipeline;
    const MarkerFrame& m = p.filtered;
    auto s = std::make_shared<ViewState>();
    const int n = layout_->size();
    s->frame_index = m.index;
    s->time_s = m.source_time_s;
    s->layout = layout_;
    s->markers.resize(n, 3);
    s->state.assign(static_cast<size_t>(n), SampleState::Occluded);
    for (int i = 0; i < n && i < m.size(); ++i) {
        SampleState st = m.state[static_cast<size_t>(i)];
        if (has_position(st) && m.P.row(i).allFinite()) last_pos_.row(i) = m.P.row(i);
        else if (st != SampleState::Rejected) st = SampleState::Occluded;
        // A rejected measurement is shown where it was (the raw sample), the rest where known.
        const bool rejected_here = st == SampleState::Rejected && p.raw.P.row(i).allFinite();
        s->markers.row(i) = rejected_here ? Eigen::RowVector3d(p.raw.P.row(i)) : Eigen::RowVector3d(last_pos_.row(i));
        s->state[static_cast<size_t>(i)] = st;
    }
    s->occlusion_pct.resize(static_cast<size_t>(n));
    for (int i = 0; i < n; ++i)
        s->occlusion_pct[static_cast<size_t>(i)] =
            frames_ > 0 ? static_cast<float>(100.0 * static_cast<double>(occluded_[static_cast<size_t>(i)]) / static_cast<double>(frames_)) : 0.f;
    s->innovation.resize(static_cast<size_t>(n));
    for (int i = 0; i < n; ++i)
        s->innovation[static_cast<size_t>(i)] = i < p.innovation_sigmas.size() ? p.innovation_sigmas[i] : 0.f;
    s->rigid_residual_mm = p.rigid_rms_mm;
    s->up = Eigen::Vector3d::UnitZ();  // display space is capture space: takes and feeds are Z-up
    if (p.pose_status != clean::PoseStatus::None) s->head_pose = p.head_pose;
    if (f.V && mesh_) {
        s->mesh = mesh_;
        s->V = std::make_shared<const Eigen::MatrixX3f>(f.V->cast<float>());
        s->mesh_pose = f.mesh_pose;
        s->control_triangles = triangles_;
        const std::vector<deform::SurfacePatch> patches = engine_->face()->deformer().control_surface();
        if (!patches.empty()) {
            auto surf = std::make_shared<std::vector<Eigen::Matrix<float, 10, 3>>>(patches.size());
            for (size_t k = 0; k < patches.size(); ++k) (*surf)[k] = patches[k].control.cast<float>();
            s->surface = std::move(surf);
        }
    }
    // Receive → published latency over the last published states.
    const double lat_ms = 1e3 * (engine_->clock().now_s() - p.raw.receive_time_s);
    latencies_.push_back(lat_ms);
    if (latencies_.size() > 120) latencies_.pop_front();
    double sum = 0, mx = 0;
    for (double l : latencies_) {
        sum += l;
        mx = std::max(mx, l);
    }
    s->feed.latency_ms = sum / static_cast<double>(latencies_.size());
    s->feed.latency_max_ms = mx;
    s->feed.nominal_rate_hz = engine_->rate_hz();
    return s;
}

void ViewSink::frame(const EngineFrame& f) noexcept {
    if (!engine_) return;
    const MarkerFrame& raw = f.pipeline->raw;
    ++frames_;
    for (int i = 0; i < raw.size() && i < static_cast<int>(occluded_.size()); ++i)
        if (!raw.valid(i)) ++occluded_[static_cast<size_t>(i)];
    if (!needs_face(f)) return;
    const double t0 = engine_->clock().now_s();
    try {
        auto s = build(f);
        if (decorate_) decorate_(*s);
        last_publish_ = engine_->clock().now_s();
        // Publish on a fixed grid of the period (the mean rate is max_hz even when frames do
        // not fall on it); after a stall, start again from now.
        if (max_hz_ > 0) {
            const double period = 1.0 / max_hz_;
            next_due_ = std::max(next_due_ + period, t0 - period + 1e-9);
            if (next_due_ <= t0) next_due_ = t0 + period;
        }
        build_s_ += last_publish_ - t0 + f.times.face_s;
        if (raw.receive_time_s >= latency_from_s_) latency_.add(last_publish_ - raw.receive_time_s);
        ++builds_;
        force_ = false;
        last_ = s;
        publish_(std::move(s));
    } catch (...) {
        // Out of memory: this state is not shown; the next one is tried.
    }
}

}  // namespace mofrag::live
