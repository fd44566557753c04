#include "app/view_adapter.h"

#include <chrono>
#include <ctime>

#include "capture/recorder.h"
#include "core/error.h"
#include "core/rigid_alignment.h"
#include "viewer/audio_player.h"

namespace mofrag::app {

std::unique_ptr<FaceDriver> FaceDriver::make(const sim::FaceRig& rig, const MarkerLayout& layout,
                                             deform::Method method, std::string* why) {
    auto d = std::unique_ptr<FaceDriver>(new FaceDriver());
    // The deformer sees the face markers only: the jig sits off the skin on a rigid frame.
    std::vector<MarkerInfo> face;
    std::vector<int> rig_rows;
    for (int i = 0; i < rig.layout.size(); ++i) {
        const MarkerInfo& m = rig.layout[i];
        if (m.group == MarkerGroup::Jig || !m.vertex) continue;
        face.push_back(m);
        rig_rows.push_back(i);
    }
    d->face_rest_.resize(static_cast<Eigen::Index>(face.size()), 3);
    for (size_t k = 0; k < face.size(); ++k) {
        int v = *face[k].vertex;
        if (v < 0 || v >= rig.neutral.vertex_count()) {
            if (why) *why = "rig marker " + face[k].name + " is bound to a vertex outside the mesh";
            return nullptr;
        }
        d->face_rest_.row(static_cast<Eigen::Index>(k)) = rig.neutral.V.row(v);
        auto row = layout.index_of(face[k].name);
        d->face_rows_.push_back(row ? *row : -1);
        if (row) ++d->matched_;
    }
    if (d->matched_ < 3) {
        if (why) *why = "the take shares only " + std::to_string(d->matched_) + " marker names with the " + rig.name + " rig";
        return nullptr;
    }
    int j = 0;
    for (int i = 0; i < rig.layout.size(); ++i)
        if (rig.layout[i].group == MarkerGroup::Jig) {
            auto row = layout.index_of(rig.layout[i].name);
            d->jig_rows_.push_back(row ? *row : -1);
            ++j;
        }
    d->jig_rest_ = rig.jig_rest;
    if (d->jig_rest_.rows() != static_cast<Eigen::Index>(d->jig_rows_.size())) {
        d->jig_rows_.clear();  // no usable jig: the take is taken to be in mesh (head) space
        d->jig_rest_.resize(0, 3);
    }
    MarkerLayout face_layout(face);
    // One thread: the viewer deforms at most 60 times a second on the producer thread, and
    // OpenMP workers spinning between frames would take the cores the UI thread and the
    // software rasteriser need (measured: half the UI frame rate on two cores).
    deform::DeformOptions dopt;
    dopt.threads = 1;
    d->deformer_ = deform::make_deformer(method, rig.neutral, face_layout, d->face_rest_, dopt);
    d->mesh_ = std::make_shared<Mesh>(rig.neutral);
    const Eigen::MatrixX3i T = d->deformer_->control_triangles();
    if (T.rows() > 0) {
        auto tri = std::make_shared<Eigen::MatrixX3i>(T.rows(), 3);
        Eigen::Index kept = 0;
        for (Eigen::Index t = 0; t < T.rows(); ++t) {
            int r[3];
            bool ok = true;
            for (int k = 0; k < 3; ++k) {
                const int m = T(t, k);
                r[k] = m >= 0 && m < static_cast<int>(d->face_rows_.size()) ? d->face_rows_[static_cast<size_t>(m)] : -1;
                ok = ok && r[k] >= 0;
            }
            if (ok) tri->row(kept++) << r[0], r[1], r[2];
        }
        tri->conservativeResize(kept, 3);
        d->triangles_ = std::move(tri);
    }
    d->face_P_ = d->face_rest_;
    d->face_state_.assign(face.size(), SampleState::Measured);
    d->V_.resize(rig.neutral.vertex_count(), 3);
    d->a_.resize(3, static_cast<Eigen::Index>(d->jig_rows_.size()));
    d->b_.resize(3, static_cast<Eigen::Index>(d->jig_rows_.size()));
    d->w_.resize(d->jig_rows_.size());
    return d;
}

void FaceDriver::drive(const Positions& P, const std::vector<SampleState>& state, Eigen::MatrixX3f& V_out,
                       Eigen::Isometry3d& pose) noexcept {
    const int n = static_cast<int>(P.rows());
    auto usable = [&](int r) {
        return r >= 0 && r < n && r < static_cast<int>(state.size()) && has_position(state[static_cast<size_t>(r)]) &&
               P.row(r).allFinite();
    };
    if (!jig_rows_.empty()) {
        int visible = 0;
        for (size_t k = 0; k < jig_rows_.size(); ++k) {
            int r = jig_rows_[k];
            a_.col(static_cast<Eigen::Index>(k)) = jig_rest_.row(static_cast<Eigen::Index>(k)).transpose();
            if (usable(r)) {
                b_.col(static_cast<Eigen::Index>(k)) = P.row(r).transpose();
                w_[k] = 1;
                ++visible;
            } else {
                b_.col(static_cast<Eigen::Index>(k)).setZero();
                w_[k] = 0;
            }
        }
        if (visible >= 3)
            if (const auto T = rigid_alignment(a_, b_, w_.data())) pose_ = *T;  // else hold
    }
    const Eigen::Isometry3d inv = pose_.inverse();
    for (size_t k = 0; k < face_rows_.size(); ++k) {
        int r = face_rows_[k];
        if (usable(r)) {
            face_P_.row(static_cast<Eigen::Index>(k)) = (inv * Eigen::Vector3d(P.row(r).transpose())).transpose();
            face_state_[k] = state[static_cast<size_t>(r)];
        } else {
            face_state_[k] = SampleState::Occluded;  // the deformer holds its last position
        }
    }
    deformer_->deform(face_P_, face_state_, V_);
    if (V_out.rows() != V_.rows()) V_out.resize(V_.rows(), 3);
    const Eigen::Matrix3d R = pose_.linear();
    const Eigen::Vector3d t = pose_.translation();
    for (Eigen::Index i = 0; i < V_.rows(); ++i)
        V_out.row(i) = (R * V_.row(i).transpose() + t).transpose().cast<float>();
    pose = pose_;
}

std::shared_ptr<const std::vector<Eigen::Matrix<float, 10, 3>>> FaceDriver::control_surface() const {
    std::vector<deform::SurfacePatch> patches = deformer_->control_surface();
    if (patches.empty()) return nullptr;
    auto out = std::make_shared<std::vector<Eigen::Matrix<float, 10, 3>>>(patches.size());
    const Eigen::Matrix3d R = pose_.linear();
    const Eigen::Vector3d t = pose_.translation();
    for (size_t p = 0; p < patches.size(); ++p)
        for (int k = 0; k < 10; ++k)
            (*out)[p].row(k) = (R * patches[p].control.row(k).transpose() + t).transpose().cast<float>();
    return out;
}

ViewStateBuilder::ViewStateBuilder(const MarkerLayout& layout, FaceDriver* face)
    : layout_(std::make_shared<MarkerLayout>(layout)), face_(face) {
    last_ = Positions::Zero(layout.size(), 3);
    seen_.assign(static_cast<size_t>(layout.size()), false);
    occluded_.assign(static_cast<size_t>(layout.size()), 0);
}

void ViewStateBuilder::reset_statistics() {
    std::fill(occluded_.begin(), occluded_.end(), 0);
    frames_ = 0;
}

std::shared_ptr<viewer::ViewState> ViewStateBuilder::build(const MarkerFrame& f) {
    auto s = std::make_shared<viewer::ViewState>();
    const int n = layout_->size();
    s->frame_index = f.index;
    s->time_s = f.source_time_s;
    s->layout = layout_;
    s->markers.resize(n, 3);
    s->state.assign(static_cast<size_t>(n), SampleState::Occluded);
    ++frames_;
    for (int i = 0; i < n; ++i) {
        bool in = i < f.size() && i < static_cast<int>(f.state.size());
        SampleState st = in ? f.state[static_cast<size_t>(i)] : SampleState::Occluded;
        if (in && has_position(st) && f.P.row(i).allFinite()) {
            last_.row(i) = f.P.row(i);
            seen_[static_cast<size_t>(i)] = true;
        } else if (st != SampleState::Rejected) {
            st = SampleState::Occluded;
        }
        if (st == SampleState::Rejected && in && f.P.row(i).allFinite()) {
            s->markers.row(i) = f.P.row(i);  // show where the rejected measurement was
        } else {
            s->markers.row(i) = last_.row(i);
        }
        s->state[static_cast<size_t>(i)] = st;
        if (st == SampleState::Occluded) ++occluded_[static_cast<size_t>(i)];
    }
    s->occlusion_pct.resize(static_cast<size_t>(n));
    for (int i = 0; i < n; ++i)
        s->occlusion_pct[static_cast<size_t>(i)] =
            static_cast<float>(100.0 * static_cast<double>(occluded_[static_cast<size_t>(i)]) / static_cast<double>(frames_));
    if (face_) {
        auto V = std::make_shared<Eigen::MatrixX3f>();
        Eigen::Isometry3d pose;
        face_->drive(f.P.rows() >= n ? Positions(f.P.topRows(n)) : last_, s->state, *V, pose);
        s->mesh = face_->mesh();
        s->V = V;
        s->head_pose = pose;
        s->control_triangles = face_->control_triangles();
        s->surface = face_->control_surface();
    }
    return s;
}

std::filesystem::path recording_path(const std::filesystem::path& dir) {
    std::time_t now = std::time(nullptr);
    char buf[64];
    std::strftime(buf, sizeof buf, "view_%Y%m%d_%H%M%S.c3d", std::localtime(&now));
    std::filesystem::path p = dir / buf;
    for (int k = 2; std::filesystem::exists(p); ++k)
        p = dir / (std::string(buf, std::strlen(buf) - 4) + "_" + std::to_string(k) + ".c3d");
    return p;
}

RecordSwitch::RecordSwitch(std::filesystem::path dir, std::optional<std::filesystem::path> fixed_path)
    : dir_(std::move(dir)), fixed_(std::move(fixed_path)) {}

RecordSwitch::~RecordSwitch() {
    try {
        close();
    } catch (...) {
    }
}

void RecordSwitch::on_frame(const MarkerFrame& raw, const MarkerLayout& layout, double rate_hz) {
    const bool want = requested_.load();
    if (want && !open_) {
        std::filesystem::path p = fixed_ ? *fixed_ : recording_path(dir_);
        if (p.has_parent_path()) std::filesystem::create_directories(p.parent_path());
        recorder_ = std::make_unique<capture::Recorder>(p);
        path_ = p.string();
        frames_ = 0;
        open_ = true;
    } else if (!want && open_) {
        close();
        return;
    }
    if (open_) {
        recorder_->append(raw, layout, rate_hz > 0 ? rate_hz : 60.0);
        ++frames_;
    }
}

void RecordSwitch::close() {
    if (recorder_) recorder_->close();
    recorder_.reset();
    open_ = false;
}

TakePlayer::TakePlayer(Take take, std::string source, std::unique_ptr<FaceDriver> face, Publish publish,
                       std::filesystem::path record_dir, std::optional<std::filesystem::path> record_path, bool loop)
    : take_(std::move(take)),
      source_(std::move(source)),
      face_(std::move(face)),
      publish_(std::move(publish)),
      record_(std::move(record_dir), std::move(record_path)),
      loop_(loop) {
    if (take_.frames.empty()) throw Error(source_ + ": the take has no frames");
    if (!(take_.rate_hz > 0)) take_.rate_hz = 60;
}

TakePlayer::~TakePlayer() { stop(); }

void TakePlayer::start() { thread_ = std::thread([this] { run(); }); }

void TakePlayer::stop() {
    stop_ = true;
    if (thread_.joinable()) thread_.join();
    record_.close();
}

void TakePlayer::step(int frames) {
    playing_ = false;
    step_.fetch_add(frames);
}

void TakePlayer::set_speed(double speed) { speed_.store(std::clamp(speed, 0.05, 16.0)); }

void TakePlayer::seek(std::int64_t position) { seek_to_.store(std::max<std::int64_t>(0, position)); }

std::string TakePlayer::recorded_path() const {
    std::lock_guard lock(path_mutex_);
    return recorded_;
}

void TakePlayer::run() {
    using clock = std::chrono::steady_clock;
    ViewStateBuilder builder(take_.layout, face_.get());
    const std::int64_t n = take_.frame_count();
    double pos = 0;  // fractional frame position
    std::int64_t shown = -1;
    auto last = clock::now();
    auto rate_t0 = clock::now();
    std::int64_t rate_frames = 0;
    double rate_measured = 0;
    std::int64_t received = 0;
    while (!stop_) {
        auto now = clock::now();
        double dt = std::chrono::duration<double>(now - last).count();
        last = now;
        std::int64_t s = seek_to_.exchange(-1);
        if (s >= 0) pos = static_cast<double>(std::min(s, n - 1));
        int st = step_.exchange(0);
        if (st != 0) pos = std::clamp(std::floor(pos) + st, 0.0, static_cast<double>(n - 1));
        if (audio_) {  // the audio clock leads; the controls move it
            audio_->set_speed(speed_.load());
            audio_->set_playing(playing_.load());
            if (s >= 0 || st != 0) audio_->seek(pos / take_.rate_hz);
        }
        if (playing_) {
            if (audio_)
                pos = audio_->position_s() * take_.rate_hz;
            else
                pos += dt * take_.rate_hz * speed_.load();
            if (pos >= static_cast<double>(n)) {
                if (loop_) {
                    pos = std::fmod(pos, static_cast<double>(n));
                    if (audio_) audio_->seek(pos / take_.rate_hz);
                    builder.reset_statistics();
                } else {
                    pos = static_cast<double>(n - 1);
                    playing_ = false;
                    if (audio_) audio_->set_playing(false);
                }
            }
        }
        const auto k = static_cast<std::int64_t>(pos);
        if (k != shown) {
            const MarkerFrame& f = take_.frames[static_cast<size_t>(k)];
            try {
                record_.on_frame(f, take_.layout, take_.rate_hz);
            } catch (const std::exception&) {
                record_.request(false);
                record_.close();
            }
            if (!record_.path().empty()) {
                std::lock_guard lock(path_mutex_);
                recorded_ = record_.path();
            }
            auto v = builder.build(f);
            ++received;
            ++rate_frames;
            double rt = std::chrono::duration<double>(clock::now() - rate_t0).count();
            if (rt >= 1.0) {
                rate_measured = static_cast<double>(rate_frames) / rt;
                rate_frames = 0;
                rate_t0 = clock::now();
            }
            v->feed.source = source_;
            v->feed.nominal_rate_hz = take_.rate_hz;
            v->feed.rate_hz = rate_measured;
            v->feed.received = received;
            v->frame_count = n;
            v->position = k;
            v->rate_hz = take_.rate_hz;
            v->playing = playing_;
            v->speed = speed_;
            v->recording = record_.recording();
            v->record_path = record_.path();
            v->recorded_frames = record_.frames();
            v->audio = audio_line_;
            publish_(v);
            shown = k;
            last_ = v;
        } else if (last_ && (last_->playing != playing_.load() || last_->speed != speed_.load() ||
                             last_->recording != record_.recording())) {
            // Same frame, new controls: republish so the buttons reflect the change.
            auto v = std::make_shared<viewer::ViewState>(*last_);
            v->playing = playing_;
            v->speed = speed_;
            v->recording = record_.recording();
            v->record_path = record_.path();
            last_ = v;
            publish_(v);
        }
        std::this_thread::sleep_for(std::chrono::microseconds(
            playing_ ? std::max<long>(200, static_cast<long>(0.5e6 / (take_.rate_hz * speed_.load()))) : 5000));
    }
    record_.close();
    if (!record_.path().empty()) {
        std::lock_guard lock(path_mutex_);
        recorded_ = record_.path();
    }
}

}  // namespace mofrag::app
