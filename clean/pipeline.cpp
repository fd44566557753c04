#include "clean/pipeline.h"

#include <Eigen/LU>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <thread>

#include "core/error.h"

namespace mofrag::clean {

bool PipelineOptions::valid(std::string* why) const {
    if (filter && !kalman.valid(why)) return false;
    if (stabilize && !rigid.valid(why)) return false;
    if (!(speed > 0) || !std::isfinite(speed)) {
        if (why) *why = "pipeline: speed must be > 0";
        return false;
    }
    if (estimate_noise && (!(noise_floor_mm > 0) || !std::isfinite(noise_floor_mm))) {
        if (why) *why = "pipeline: noise_floor_mm must be > 0";
        return false;
    }
    if (max_frames < 0) {
        if (why) *why = "pipeline: max_frames must be >= 0";
        return false;
    }
    return true;
}

Pipeline::Pipeline(const MarkerLayout& layout, const PipelineOptions& options, const Clock* clock)
    : layout_(layout), options_(options), clock_(clock ? clock : &own_clock_) {
    std::string why;
    if (!options_.valid(&why)) throw UsageError(why);
    const int M = layout_.size();
    if (options_.stabilize) {
        if (options_.rigid.jig.empty()) options_.rigid.jig = jig_rows_by_name(layout_);
        if (options_.rigid.stable.empty()) {
            for (auto g : {MarkerGroup::Forehead, MarkerGroup::Nose})
                for (int r : layout_.indices_in(g)) options_.rigid.stable.push_back(r);
        }
        for (int r : options_.rigid.jig)
            if (r >= M) throw UsageError("pipeline: jig row " + std::to_string(r) + " outside the layout of " + std::to_string(M) + " markers");
        for (int r : options_.rigid.stable)
            if (r >= M) throw UsageError("pipeline: stable row " + std::to_string(r) + " outside the layout of " + std::to_string(M) + " markers");
        if (!options_.rigid.valid(&why)) throw UsageError(why);
        const int band = static_cast<int>(options_.rigid.jig.size());
        auto_stable_ = options_.rigid.stable.empty() && options_.auto_stable_count > 0 && band >= 3 && band < kJigAlone;
        head_space_ = options_.filter && static_cast<int>(options_.rigid.jig.size()) >= 3;
        // The band's consistency gate speaks the filter's language: the same number of
        // sigmas, the measurement noise as the floor of each marker's residual noise.
        if (head_space_ && options_.rigid.gate_sigmas == 0 && options_.kalman.gate_sigmas > 0) {
            options_.rigid.gate_sigmas = options_.kalman.gate_sigmas;
            options_.rigid.gate_floor_mm = options_.kalman.measurement_sigma_mm;
        }
    }
    if (options_.auto_stable_frames < 1) throw UsageError("pipeline: auto_stable_frames must be >= 1");
    // A measured camera noise sets the gain; the gate keeps the width it was set for.
    if (head_space_ && options_.estimate_noise && options_.kalman.gate_noise_floor_mm == 0)
        options_.kalman.gate_noise_floor_mm = options_.kalman.measurement_sigma_mm;
    resize(M);
}

void Pipeline::resize(int markers) {
    if (filters_.markers() == 0) filters_ = FilterBank(markers, options_.kalman);
    else filters_.resize(markers);
    noise_.resize(markers);
    // A grown layout keeps the jig rows; the reference is taken again from the next frames.
    rigid_ = RigidStabilizer(markers, options_.rigid);
    rigid_lagged_ = RigidStabilizer(markers, options_.rigid);
    lagged_has_reference_ = false;
    ref_state_.assign(static_cast<size_t>(markers), SampleState::Occluded);
    auto_seen_ = 0;
    auto_sum_ = Eigen::MatrixX3d::Zero(markers, 3);
    auto_sq_ = Eigen::MatrixX3d::Zero(markers, 3);
    auto_n_ = Eigen::VectorXi::Zero(markers);
    frame_.lagged_stabilized = MarkerFrame(markers);
    frame_.raw = MarkerFrame(markers);
    frame_.filtered = MarkerFrame(markers);
    frame_.stabilized = MarkerFrame(markers);
    frame_.lagged = MarkerFrame(markers);
    frame_.innovation_sigmas = Eigen::VectorXf::Zero(markers);
    head_in_ = MarkerFrame(markers);
    veto_.assign(static_cast<size_t>(markers), 0);
    kind_.assign(static_cast<size_t>(markers), 0);
    pred_ = Eigen::MatrixX3d::Zero(markers, 3);
    pred_S_ = Eigen::VectorXd::Ones(markers);
    pose_var_ = Eigen::VectorXd::Zero(markers);
    pred_ok_.assign(static_cast<size_t>(markers), 0);
    claims_ = Eigen::VectorXi::Constant(markers, -1);
    pose_ring_.assign(static_cast<size_t>(options_.kalman.fixed_lag_frames + 1), PoseRecord{});
    for (int k = layout_.size() + 1; layout_.size() < markers; ++k) {
        MarkerInfo m;
        m.name = "marker" + std::to_string(k);
        layout_.add(m);
    }
}

void Pipeline::add_sink(FrameSink sink) { sinks_.push_back(std::move(sink)); }

void Pipeline::set_reference(const Positions& P, const std::vector<SampleState>& state) {
    rigid_.set_reference(P, state);
    rigid_lagged_.set_reference(P, state);
    lagged_has_reference_ = true;
}

void Pipeline::accumulate_stable_candidates() noexcept {
    const MarkerFrame& h = frame_.stabilized;
    for (int i = 0; i < h.size(); ++i) {
        if (!h.valid(i)) continue;
        const Eigen::RowVector3d p = h.P.row(i);
        auto_sum_.row(i) += p;
        auto_sq_.row(i) += p.cwiseProduct(p);
        ++auto_n_[i];
    }
    ++auto_seen_;
}

void Pipeline::choose_stable_rows() noexcept {
    auto_stable_ = false;
    try {
        const int M = frame_.raw.size();
        std::vector<std::pair<double, int>> spread;
        for (int i = 0; i < M; ++i) {
            if (std::find(options_.rigid.jig.begin(), options_.rigid.jig.end(), i) != options_.rigid.jig.end()) continue;
            if (2 * auto_n_[i] < auto_seen_ || auto_n_[i] < 2) continue;
            const Eigen::RowVector3d mean = auto_sum_.row(i) / auto_n_[i];
            const double var = (auto_sq_.row(i) / auto_n_[i] - mean.cwiseProduct(mean)).sum();
            spread.emplace_back(std::sqrt(std::max(0.0, var)), i);
        }
        std::sort(spread.begin(), spread.end());
        const int jig = static_cast<int>(options_.rigid.jig.size());
        const int room = RigidStabilizer::kMaxFit - jig;
        const int count = std::min({options_.auto_stable_count, static_cast<int>(spread.size()), room});
        if (count <= 0) return;
        RigidOptions ro = options_.rigid;
        for (int k = 0; k < count; ++k) ro.stable.push_back(spread[static_cast<size_t>(k)].second);
        // Reference: the jig's own, and the chosen markers' mean head-space positions.
        Positions ref = rigid_.reference();
        std::fill(ref_state_.begin(), ref_state_.end(), SampleState::Occluded);
        for (int r : ro.jig)
            if (rigid_.reference_known(r)) ref_state_[static_cast<size_t>(r)] = SampleState::Measured;
        for (int r : ro.stable) {
            ref.row(r) = auto_sum_.row(r) / auto_n_[r];
            ref_state_[static_cast<size_t>(r)] = SampleState::Measured;
        }
        RigidStabilizer fresh(M, ro), fresh_lagged(M, ro);
        fresh.set_reference(ref, ref_state_);
        fresh_lagged.set_reference(ref, ref_state_);
        rigid_ = std::move(fresh);
        rigid_lagged_ = std::move(fresh_lagged);
        lagged_has_reference_ = true;
        options_.rigid = std::move(ro);
    } catch (...) {
        // Out of memory: keep fitting on the jig alone.
    }
}

void Pipeline::reset() noexcept {
    filters_.reset();
    filters_.set_measurement_sigma(options_.kalman.measurement_sigma_mm);
    noise_.reset();
    noise_wait_ = 0;
    sequence_ = 0;
    has_last_time_ = false;
}

const PipelineFrame& Pipeline::process(const MarkerFrame& in) noexcept {
    const double t0 = clock_->now_s();
    if (in.size() > frame_.raw.size()) {
        try {
            resize(in.size());
        } catch (...) {
            // Out of memory while growing: keep the old size and drop the extra markers.
        }
    }
    PipelineFrame& f = frame_;
    const int M = f.raw.size();
    const int n = std::min(M, in.size());
    // Copy into the fixed buffers (no allocation: sizes match).
    for (int i = 0; i < n; ++i) {
        f.raw.P.row(i) = in.P.row(i);
        f.raw.state[static_cast<size_t>(i)] = in.state[static_cast<size_t>(i)];
        f.raw.residual[i] = i < in.residual.size() ? in.residual[i] : 0.0f;
        // NaN / inf coordinates are occlusion, never data.
        if (!in.P.row(i).allFinite() && has_position(in.state[static_cast<size_t>(i)]))
            f.raw.state[static_cast<size_t>(i)] = SampleState::Occluded;
    }
    for (int i = n; i < M; ++i) f.raw.state[static_cast<size_t>(i)] = SampleState::Occluded;
    f.raw.index = in.index;
    f.raw.source_time_s = in.source_time_s;
    f.raw.receive_time_s = in.receive_time_s;
    f.raw.timecode = in.timecode;

    double dt = 0;
    if (has_last_time_) dt = in.source_time_s - last_time_s_;
    const double nominal = options_.kalman.default_dt_s > 0 ? options_.kalman.default_dt_s : 0.01;
    if (!(dt > 0) || dt > 1.0) dt = nominal;
    last_time_s_ = in.source_time_s;
    has_last_time_ = true;
    f.dt_s = dt;
    f.measurement_sigma_mm = filters_.measurement_sigma_mm();

    f.counts = {};
    if (head_space_) {
        process_head_space(dt);
    } else {
        if (options_.filter) {
            const FilterCounts before = filters_.counts();
            filters_.update(f.raw, dt, &f.filtered, &f.innovation_sigmas);
            const FilterCounts& after = filters_.counts();
            f.counts.rejected = static_cast<int>(after.rejected - before.rejected);
            if (options_.kalman.fixed_lag_frames > 0) {
                filters_.lagged(&f.lagged);
                f.lagged.index = in.index - options_.kalman.fixed_lag_frames;
                f.lagged_valid = sequence_ >= options_.kalman.fixed_lag_frames;
            }
            f.totals = after;
        } else {
            f.filtered = f.raw;  // same sizes: copies into the buffers, no allocation
            f.innovation_sigmas.setZero();
        }
    }
    for (int i = 0; i < M; ++i) {
        switch (f.filtered.state[static_cast<size_t>(i)]) {
            case SampleState::Measured:
            case SampleState::Filled: ++f.counts.measured; break;
            case SampleState::Predicted: ++f.counts.predicted; break;
            case SampleState::Rejected: break;
            case SampleState::Occluded: ++f.counts.occluded; break;
        }
    }
    if (!options_.filter) {
        f.totals.measured += f.counts.measured;
        f.totals.occluded += f.counts.occluded;
    }

    if (head_space_) {
        // pose, head-space output and lagged frames came with the filter
    } else if (options_.stabilize) {
        const RigidResult r = rigid_.update(f.filtered, &f.stabilized);
        f.head_pose = r.pose;
        f.pose_status = r.status;
        f.rigid_rms_mm = r.rms_mm;
        f.jig_rms_mm = r.jig_rms_mm;
        f.jig_used = r.jig_used;
        f.stable_used = r.stable_used;
        if (auto_stable_ && r.status == PoseStatus::Jig) {
            accumulate_stable_candidates();
            if (auto_seen_ >= options_.auto_stable_frames) choose_stable_rows();
        }
        if (f.lagged_valid) {
            if (!lagged_has_reference_ && rigid_.has_reference()) {
                // Same head space as the online output: hand the reference on.
                for (int i = 0; i < M; ++i)
                    ref_state_[static_cast<size_t>(i)] = rigid_.reference_known(i) ? SampleState::Measured : SampleState::Occluded;
                rigid_lagged_.set_reference(rigid_.reference(), ref_state_);
                lagged_has_reference_ = true;
            }
            const RigidResult lr = rigid_lagged_.update(f.lagged, &f.lagged_stabilized);
            f.lagged_pose_status = lr.status;
            f.lagged_rigid_rms_mm = lr.rms_mm;
        } else {
            f.lagged_pose_status = PoseStatus::None;
            f.lagged_rigid_rms_mm = 0;
        }
    } else {
        f.stabilized = f.filtered;  // same sizes: copies into the buffers, no allocation
        f.head_pose.setIdentity();
        f.pose_status = PoseStatus::None;
        f.rigid_rms_mm = f.jig_rms_mm = 0;
        f.jig_used = f.stable_used = 0;
    }
    f.sequence = sequence_++;
    f.process_time_s = clock_->now_s() - t0;
    return f;
}

void Pipeline::screen_labels(double dt) noexcept {
    if (!(options_.kalman.gate_sigmas > 0)) return;
    const double g2 = options_.kalman.gate_sigmas * options_.kalman.gate_sigmas;
    const int M = head_in_.size();
    for (int i = 0; i < M; ++i) {
        Eigen::Vector3d p = Eigen::Vector3d::Zero();
        double S = 1;
        pred_ok_[static_cast<size_t>(i)] = filters_.predicted(i, dt, &p, &S) ? 1 : 0;
        pred_.row(i) = p.transpose();
        pred_S_[i] = S;
        claims_[i] = -1;
    }
    // A sample outside its own gate that lies inside another marker's gate has landed on
    // that marker's place: a ghost taking this label, or one of two exchanged labels. Inside
    // its own gate a sample is the marker's, however near others; a sample starting a track
    // is never refused (a marker back from a gap may reappear beside another one).
    auto measured = [&](int k) {
        const SampleState s = head_in_.state[static_cast<size_t>(k)];
        return s == SampleState::Measured || s == SampleState::Filled;
    };
    for (int i = 0; i < M; ++i) {
        const auto si = static_cast<size_t>(i);
        if (veto_[si] || !measured(i)) continue;
        const Eigen::RowVector3d z = head_in_.P.row(i);
        if (!pred_ok_[si] || (z - pred_.row(i)).squaredNorm() / (pred_S_[i] + pose_var_[i]) <= g2) continue;
        int best = -1;
        double best_d2 = g2;
        for (int j = 0; j < M; ++j) {
            if (j == i || !pred_ok_[static_cast<size_t>(j)]) continue;
            const double S = pred_S_[j] + pose_var_[j];
            const double d2 = (z - pred_.row(j)).squaredNorm() / S;
            if (d2 > best_d2) continue;
            best = j;
            best_d2 = d2;
        }
        claims_[i] = best;
    }
    for (int i = 0; i < M; ++i) {
        const int j = claims_[i];
        if (j < 0) continue;
        veto_[static_cast<size_t>(i)] = 1;
        kind_[static_cast<size_t>(i)] = claims_[j] == i ? 3 : 2;
    }
}

void Pipeline::pose_variance(PoseStatus status) noexcept {
    // A head-space sample carries the error of the pose that took it there: translation noise
    // σ²/Σw and rotation noise σ² J⁻¹ (J = Σ wᵢ (|aᵢ|² I − aᵢaᵢᵀ) over the markers that made
    // the fit, about their weighted centroid) seen at the sample's lever arm x: per axis
    // σ² (1/Σw + tr([x]ₓ J⁻¹ [x]ₓᵀ) / 3), σ² the fitted markers' residual noise. Without a
    // band fit none is known: zero.
    pose_var_.setZero();
    if (status != PoseStatus::Jig) return;
    const Positions& ref = rigid_.reference();
    auto weight = [&](int row, double w) {
        return has_position(head_in_.state[static_cast<size_t>(row)]) && !rigid_.outlier(row) && rigid_.reference_known(row) ? w : 0.0;
    };
    const double ws = options_.rigid.stable_weight;
    Eigen::Vector3d c = Eigen::Vector3d::Zero();
    double var = 0, wsum = 0;
    int jig_in = 0;
    auto add_centroid = [&](int row, double w) {
        w = weight(row, w);
        if (!(w > 0)) return;
        c += w * ref.row(row).transpose();
        var += w * rigid_.residual_var(row);
        wsum += w;
    };
    for (int row : options_.rigid.jig) {
        jig_in += weight(row, 1.0) > 0;
        add_centroid(row, 1.0);
    }
    for (int row : options_.rigid.stable) add_centroid(row, ws);
    if (jig_in < 3 || !(wsum > 0)) return;
    c /= wsum;
    var /= wsum;
    Eigen::Matrix3d J = Eigen::Matrix3d::Zero();
    auto add_inertia = [&](int row, double w) {
        w = weight(row, w);
        if (!(w > 0)) return;
        const Eigen::Vector3d a = ref.row(row).transpose() - c;
        J += w * (a.squaredNorm() * Eigen::Matrix3d::Identity() - a * a.transpose());
    };
    for (int row : options_.rigid.jig) add_inertia(row, 1.0);
    for (int row : options_.rigid.stable) add_inertia(row, ws);
    const Eigen::Matrix3d Ji = J.inverse();
    if (!Ji.allFinite()) return;
    const double tr = Ji.trace();
    for (int i = 0; i < head_in_.size(); ++i) {
        const Eigen::Vector3d x = head_in_.P.row(i).transpose() - c;
        // tr([x]ₓ J⁻¹ [x]ₓᵀ) = tr(J⁻¹) |x|² − xᵀ J⁻¹ x
        const double v = var * (1.0 / wsum + (tr * x.squaredNorm() - x.dot(Ji * x)) / 3.0);
        pose_var_[i] = std::isfinite(v) ? v : 0.0;
    }
}

void Pipeline::process_head_space(double dt) noexcept {
    PipelineFrame& f = frame_;
    const int M = f.raw.size();
    const RigidResult r = rigid_.estimate(f.raw);
    f.head_pose = r.status == PoseStatus::None ? Eigen::Isometry3d::Identity() : r.pose;
    f.pose_status = r.status;
    f.rigid_rms_mm = r.rms_mm;
    f.jig_rms_mm = r.jig_rms_mm;
    f.jig_used = r.jig_used;
    f.stable_used = r.stable_used;
    const Eigen::Isometry3d inv = f.head_pose.inverse(Eigen::Isometry);
    const Eigen::Matrix3d Ri = inv.linear();
    const Eigen::Vector3d ti = inv.translation();
    for (int i = 0; i < M; ++i) {
        const auto si = static_cast<size_t>(i);
        head_in_.P.row(i) = (Ri * f.raw.P.row(i).transpose() + ti).transpose();
        head_in_.state[si] = f.raw.state[si];
        head_in_.residual[i] = f.raw.residual[i];
        veto_[si] = 0;
        kind_[si] = 0;
    }
    head_in_.index = f.raw.index;
    head_in_.source_time_s = f.raw.source_time_s;
    head_in_.receive_time_s = f.raw.receive_time_s;
    head_in_.timecode = f.raw.timecode;
    if (r.status != PoseStatus::None && options_.rigid.gate_sigmas > 0) {
        for (int row : options_.rigid.jig) {
            const auto sr = static_cast<size_t>(row);
            if (row < M && has_position(f.raw.state[sr]) && rigid_.outlier(row)) {
                veto_[sr] = 1;
                kind_[sr] = 1;
            }
        }
    }
    pose_variance(r.status);
    if (options_.estimate_noise && r.status != PoseStatus::None) {
        noise_.add(head_in_, &veto_);
        // The estimate moves slowly: the filters take it every tenth frame.
        if (--noise_wait_ <= 0) {
            noise_wait_ = 10;
            if (const std::optional<double> s = noise_.sigma_mm())
                filters_.set_measurement_sigma(std::max(options_.noise_floor_mm, *s));
        }
    }
    f.measurement_sigma_mm = filters_.measurement_sigma_mm();
    screen_labels(dt);

    const FilterCounts before = filters_.counts();
    filters_.update(head_in_, dt, &f.stabilized, &f.innovation_sigmas, &veto_, &pose_var_);
    const FilterCounts& after = filters_.counts();
    f.counts.rejected = static_cast<int>(after.rejected - before.rejected);
    for (int i = 0; i < M; ++i) {
        switch (kind_[static_cast<size_t>(i)]) {
            case 1: ++f.counts.band_outliers; break;
            case 2: ++f.counts.ghosts; break;
            case 3: ++f.counts.swaps; break;
            default: break;
        }
    }
    f.band_outliers_total += f.counts.band_outliers;
    f.ghosts_total += f.counts.ghosts;
    f.swaps_total += f.counts.swaps;
    f.totals = after;

    const Eigen::Matrix3d R = f.head_pose.linear();
    const Eigen::Vector3d t = f.head_pose.translation();
    for (int i = 0; i < M; ++i) {
        const auto si = static_cast<size_t>(i);
        f.filtered.P.row(i) = (R * f.stabilized.P.row(i).transpose() + t).transpose();
        f.filtered.state[si] = f.stabilized.state[si];
        f.filtered.residual[i] = f.stabilized.residual[i];
    }
    f.filtered.index = f.stabilized.index;
    f.filtered.source_time_s = f.stabilized.source_time_s;
    f.filtered.receive_time_s = f.stabilized.receive_time_s;
    f.filtered.timecode = f.stabilized.timecode;

    const int L = options_.kalman.fixed_lag_frames;
    if (L > 0) {
        // The smoother runs in head space; its frame is posed back with the pose of its own
        // (past) frame, so both lagged outputs share the online head space.
        const auto slots = static_cast<std::int64_t>(pose_ring_.size());
        pose_ring_[static_cast<size_t>(sequence_ % slots)] = PoseRecord{f.head_pose, r.status, r.rms_mm};
        filters_.lagged(&f.lagged_stabilized);
        f.lagged_valid = sequence_ >= L;
        const PoseRecord& pr = pose_ring_[static_cast<size_t>(((sequence_ - L) % slots + slots) % slots)];
        const Eigen::Matrix3d LR = pr.pose.linear();
        const Eigen::Vector3d lt = pr.pose.translation();
        for (int i = 0; i < M; ++i) {
            f.lagged.P.row(i) = (LR * f.lagged_stabilized.P.row(i).transpose() + lt).transpose();
            f.lagged.state[static_cast<size_t>(i)] = f.lagged_stabilized.state[static_cast<size_t>(i)];
        }
        f.lagged.index = f.lagged_stabilized.index = f.raw.index - L;
        f.lagged_pose_status = f.lagged_valid ? pr.status : PoseStatus::None;
        f.lagged_rigid_rms_mm = f.lagged_valid ? pr.rms_mm : 0;
    }
    if (auto_stable_ && r.status == PoseStatus::Jig) {
        accumulate_stable_candidates();
        if (auto_seen_ >= options_.auto_stable_frames) choose_stable_rows();
    }
}

PipelineSummary Pipeline::run(FrameSource& source) {
    PipelineSummary s;
    stop_.store(false);
    double rms_sum = 0;
    std::int64_t rms_n = 0;
    double time_sum = 0;
    bool paced = false;
    double wall0 = 0, src0 = 0;
    while (!stop_.load()) {
        if (options_.max_frames > 0 && s.frames >= options_.max_frames) break;
        std::optional<MarkerFrame> in = source.next();
        if (!in) {
            if (source.finished()) break;
            continue;  // live timeout: try again
        }
        if (options_.realtime) {
            if (!paced) {
                wall0 = clock_->now_s();
                src0 = in->source_time_s;
                paced = true;
            } else {
                const double due = wall0 + (in->source_time_s - src0) / options_.speed;
                const double wait = due - clock_->now_s();
                if (wait > 0 && wait < 10.0)
                    std::this_thread::sleep_for(std::chrono::duration<double>(wait));
            }
        }
        const PipelineFrame& f = process(*in);
        for (auto& sink : sinks_) sink(f);
        ++s.frames;
        time_sum += f.process_time_s;
        s.process_max_us = std::max(s.process_max_us, f.process_time_s * 1e6);
        switch (f.pose_status) {
            case PoseStatus::Jig: ++s.pose_jig; break;
            case PoseStatus::Degraded: ++s.pose_degraded; break;
            case PoseStatus::Held: ++s.pose_held; break;
            case PoseStatus::None: ++s.pose_none; break;
        }
        if (f.pose_status == PoseStatus::Jig || f.pose_status == PoseStatus::Degraded) {
            rms_sum += f.rigid_rms_mm;
            ++rms_n;
        }
    }
    s.totals = frame_.totals;
    s.rigid_rms_mean_mm = rms_n > 0 ? rms_sum / static_cast<double>(rms_n) : 0;
    s.process_mean_us = s.frames > 0 ? time_sum / static_cast<double>(s.frames) * 1e6 : 0;
    return s;
}

}  // namespace mofrag::clean
