#include "clean/kalman_filter.h"

#include <Eigen/LU>
#include <algorithm>
#include <cmath>

namespace mofrag::clean {

bool KalmanOptions::valid(std::string* why) const {
    auto fail = [&](const char* m) {
        if (why) *why = m;
        return false;
    };
    if (!(measurement_sigma_mm > 0) || !std::isfinite(measurement_sigma_mm))
        return fail("kalman: measurement_sigma_mm must be > 0");
    if (!(process_noise > 0) || !std::isfinite(process_noise))
        return fail("kalman: process_noise must be > 0");
    if (!(gate_sigmas >= 0) || !std::isfinite(gate_sigmas))
        return fail("kalman: gate_sigmas must be >= 0 (0 disables the gate)");
    if (!(gate_noise_floor_mm >= 0) || !std::isfinite(gate_noise_floor_mm))
        return fail("kalman: gate_noise_floor_mm must be >= 0");
    if (gate_sigmas > 0 && gate_sigmas < 2)
        return fail("kalman: gate_sigmas below 2 would reject ordinary noise");
    if (!(gate_adapt >= 0) || gate_adapt > 1) return fail("kalman: gate_adapt must be in [0, 1]");
    if (reacquire_after < 0) return fail("kalman: reacquire_after must be >= 0");
    if (max_predict_frames < 0) return fail("kalman: max_predict_frames must be >= 0");
    if (fixed_lag_frames < 0 || fixed_lag_frames > MarkerKalman::kMaxLag)
        return fail("kalman: fixed_lag_frames must be in [0, 32]");
    if (!(initial_velocity_sigma_mm_s > 0) || !(initial_accel_sigma_mm_s2 > 0))
        return fail("kalman: initial sigmas must be > 0");
    if (!(default_dt_s >= 0) || default_dt_s > 1) return fail("kalman: default_dt_s must be in [0, 1] s");
    return true;
}

namespace {

using Mat = Eigen::Matrix3d;
using State = Eigen::Matrix3d;

// Transition and process noise of the chosen model (n × n in the top-left of 3 × 3).
void model_matrices(MotionModel m, double q, double dt, Mat* F, Mat* Q) {
    F->setZero();
    Q->setZero();
    const double dt2 = dt * dt, dt3 = dt2 * dt;
    if (m == MotionModel::ConstantVelocity) {
        *F << 1, dt, 0, 0, 1, 0, 0, 0, 0;
        (*Q)(0, 0) = q * dt3 / 3;
        (*Q)(0, 1) = (*Q)(1, 0) = q * dt2 / 2;
        (*Q)(1, 1) = q * dt;
    } else {
        const double dt4 = dt3 * dt, dt5 = dt4 * dt;
        *F << 1, dt, dt2 / 2, 0, 1, dt, 0, 0, 1;
        *Q << dt5 / 20, dt4 / 8, dt3 / 6, dt4 / 8, dt3 / 3, dt2 / 2, dt3 / 6, dt2 / 2, dt;
        *Q *= q;
    }
}

// Smoother gain G = Pf Fᵀ Pp⁻¹ on the model's n × n block (fixed size: no allocation).
template <int N>
Mat smoother_gain_n(const Mat& Pf, const Mat& F, const Mat& Pp) {
    using M = Eigen::Matrix<double, N, N>;
    const M pf = Pf.topLeftCorner<N, N>(), f = F.topLeftCorner<N, N>(), pp = Pp.topLeftCorner<N, N>();
    const M g = pf * f.transpose() * pp.inverse();
    Mat G = Mat::Zero();
    G.topLeftCorner<N, N>() = g;
    return G;
}

Mat smoother_gain(int n, const Mat& Pf, const Mat& F, const Mat& Pp) {
    return n == 2 ? smoother_gain_n<2>(Pf, F, Pp) : smoother_gain_n<3>(Pf, F, Pp);
}

bool finite3(const Eigen::Vector3d& z) { return z.allFinite(); }

// Innovation variance the gate tests against (per axis, mm²): the prediction's plus the
// measurement noise, the latter never below gate_noise_floor_mm.
double gate_variance(double P00, double r, const KalmanOptions& o) {
    return P00 + std::max(r, o.gate_noise_floor_mm * o.gate_noise_floor_mm);
}

}  // namespace

MarkerKalman::MarkerKalman(const KalmanOptions& options) : options_(options) {
    options_.fixed_lag_frames = std::clamp(options_.fixed_lag_frames, 0, kMaxLag);
    n_ = options_.state_dim();
}

void MarkerKalman::set_measurement_sigma(double sigma_mm) noexcept {
    if (sigma_mm > 0 && std::isfinite(sigma_mm)) options_.measurement_sigma_mm = sigma_mm;
}

void MarkerKalman::reset() noexcept {
    tracking_ = false;
    gap_ = 0;
    consecutive_rejects_ = 0;
    head_ = -1;
    count_ = 0;
    lagged_valid_ = false;
}

void MarkerKalman::transition(double dt, Mat* F, Mat* Q) const noexcept {
    model_matrices(options_.model, options_.process_noise, dt, F, Q);
}

void MarkerKalman::start(const Eigen::Vector3d& z) noexcept {
    x_.setZero();
    x_.row(0) = z.transpose();
    P_.setZero();
    const double r = options_.measurement_sigma_mm * options_.measurement_sigma_mm;
    P_(0, 0) = r;
    P_(1, 1) = options_.initial_velocity_sigma_mm_s * options_.initial_velocity_sigma_mm_s;
    if (n_ == 3) P_(2, 2) = options_.initial_accel_sigma_mm_s2 * options_.initial_accel_sigma_mm_s2;
    tracking_ = true;
    gap_ = 0;
    consecutive_rejects_ = 0;
    innovation_power_ = 1;
}

FilteredSample MarkerKalman::update(const Eigen::Vector3d* z, double dt_s, double extra_var) noexcept {
    FilteredSample out;
    const double dt = dt_s > 0 && std::isfinite(dt_s) ? dt_s
                      : options_.default_dt_s > 0     ? options_.default_dt_s
                                                      : 0.01;
    const bool have_z = z != nullptr && finite3(*z);
    Mat F, Q;
    transition(dt, &F, &Q);

    if (!tracking_) {
        if (!have_z) {
            out.state = SampleState::Occluded;
            out.result = StepResult::Lost;
            push_history(F, false, false);
            smooth_lag();
            return out;
        }
        start(*z);
        out.result = StepResult::Started;
        out.state = SampleState::Measured;
        push_history(F, true, true);
        // Predicted = filtered for a fresh start (no smoothing across it).
        Step& s = hist_[static_cast<size_t>(head_)];
        s.xp = s.xf;
        s.Pp = s.Pf;
    } else {
        const State xp = F * x_;
        const Mat Pp = F * P_ * F.transpose() + Q;
        const double r = options_.measurement_sigma_mm * options_.measurement_sigma_mm;
        const double gate_extra = extra_var > 0 && std::isfinite(extra_var) ? extra_var : 0.0;
        if (!have_z) {
            ++gap_;
            if (gap_ > options_.max_predict_frames) {
                tracking_ = false;
                out.state = SampleState::Occluded;
                out.result = StepResult::Lost;
                push_history(F, false, false);
                smooth_lag();
                return out;
            }
            x_ = xp;
            P_ = Pp;
            out.state = SampleState::Predicted;
            out.result = StepResult::Predicted;
        } else {
            const double S = Pp(0, 0) + r;
            const Eigen::Vector3d nu = z->transpose() - xp.row(0);
            const double d2 = nu.squaredNorm() / (gate_variance(Pp(0, 0), r, options_) + gate_extra);
            out.innovation_sigmas = std::sqrt(d2);
            const double g = options_.gate_sigmas;
            // Recent innovations larger than the model expects widen the gate by as much.
            const double widen = std::max(1.0, innovation_power_);  // 1 when gate_adapt is 0
            if (g > 0 && d2 > g * g * widen) {
                ++rejected_;
                ++consecutive_rejects_;
                if (options_.reacquire_after > 0 && consecutive_rejects_ >= options_.reacquire_after) {
                    --rejected_;  // this one starts the new track
                    start(*z);
                    out.state = SampleState::Measured;
                    out.result = StepResult::Reacquired;
                    push_history(F, true, true);
                    Step& s = hist_[static_cast<size_t>(head_)];
                    s.xp = s.xf;
                    s.Pp = s.Pf;
                    out.p = x_.row(0).transpose();
                    out.v = x_.row(1).transpose();
                    out.position_sigma_mm = std::sqrt(P_(0, 0));
                    smooth_lag();
                    return out;
                }
                // A rejected measurement counts as a gap step for the predictor.
                ++gap_;
                x_ = xp;
                P_ = Pp;
                out.state = SampleState::Rejected;
                out.result = StepResult::Rejected;
            } else {
                const Eigen::Vector3d K = Pp.col(0) / S;
                x_ = xp + K * nu.transpose();
                P_ = Pp - K * Pp.row(0);
                P_ = 0.5 * (P_ + P_.transpose());
                gap_ = 0;
                consecutive_rejects_ = 0;
                const double a = options_.gate_adapt;
                innovation_power_ = (1 - a) * innovation_power_ + a * d2 / 3;
                out.state = SampleState::Measured;
                out.result = StepResult::Updated;
            }
        }
        push_history(F, true, false);
        Step& s = hist_[static_cast<size_t>(head_)];
        s.xp = xp;
        s.Pp = Pp;
    }
    out.p = x_.row(0).transpose();
    out.v = x_.row(1).transpose();
    out.position_sigma_mm = std::sqrt(std::max(0.0, P_(0, 0)));
    smooth_lag();
    return out;
}

FilteredSample MarkerKalman::veto(double dt_s) noexcept {
    const int keep = consecutive_rejects_;
    FilteredSample out = update(nullptr, dt_s);
    consecutive_rejects_ = keep;
    if (out.result == StepResult::Predicted) {
        out.state = SampleState::Rejected;
        out.result = StepResult::Rejected;
        ++rejected_;
    }
    return out;
}

bool MarkerKalman::predicted(double dt_s, Eigen::Vector3d* p, double* S) const noexcept {
    if (!tracking_) return false;
    const double dt = dt_s > 0 && std::isfinite(dt_s) ? dt_s
                      : options_.default_dt_s > 0     ? options_.default_dt_s
                                                      : 0.01;
    Mat F, Q;
    transition(dt, &F, &Q);
    // Only the position row of the prediction is needed.
    const Eigen::RowVector3d f0 = F.row(0);
    *p = (f0 * x_).transpose();
    *S = gate_variance(f0 * P_ * f0.transpose() + Q(0, 0), options_.measurement_sigma_mm * options_.measurement_sigma_mm, options_);
    return true;
}

void MarkerKalman::push_history(const Mat& F, bool valid, bool restart) noexcept {
    if (options_.fixed_lag_frames == 0) {
        head_ = 0;  // keep a single slot so callers can patch xp / Pp
        count_ = 1;
    } else {
        head_ = (head_ + 1) % (kMaxLag + 1);
        count_ = std::min(count_ + 1, kMaxLag + 1);
    }
    Step& s = hist_[static_cast<size_t>(head_)];
    s.xf = x_;
    s.Pf = P_;
    s.xp = x_;
    s.Pp = P_;
    s.F = F;
    s.valid = valid;
    s.restart = restart;
}

void MarkerKalman::smooth_lag() noexcept {
    const int L = options_.fixed_lag_frames;
    lagged_valid_ = false;
    if (L == 0 || count_ < L + 1) return;
    constexpr int R = kMaxLag + 1;
    auto at = [&](int back) -> const Step& { return hist_[static_cast<size_t>((head_ - back + R) % R)]; };
    const Step& target = at(L);
    if (!target.valid) return;
    // Extend forward from the target while the track continues without a restart.
    int e = L;  // "back" index of the newest step used
    while (e > 0 && at(e - 1).valid && !at(e - 1).restart) --e;
    State xs = at(e).xf;
    for (int k = e + 1; k <= L; ++k) {
        const Step& cur = at(k);       // earlier step
        const Step& next = at(k - 1);  // the step after it
        const Mat G = smoother_gain(n_, cur.Pf, next.F, next.Pp);
        xs = cur.xf + G * (xs - next.xp);
    }
    lagged_p_ = xs.row(0).transpose();
    lagged_valid_ = true;
}

bool MarkerKalman::lagged(Eigen::Vector3d* p) const noexcept {
    if (!lagged_valid_) return false;
    *p = lagged_p_;
    return true;
}

// ---------------------------------------------------------------------------------------

FilterBank::FilterBank(int markers, const KalmanOptions& options) : options_(options) {
    filters_.assign(static_cast<size_t>(std::max(0, markers)), MarkerKalman(options));
}

void FilterBank::resize(int markers) {
    if (markers > static_cast<int>(filters_.size()))
        filters_.resize(static_cast<size_t>(markers), MarkerKalman(options_));
}

void FilterBank::set_measurement_sigma(double sigma_mm) noexcept {
    if (!(sigma_mm > 0) || !std::isfinite(sigma_mm)) return;
    options_.measurement_sigma_mm = sigma_mm;
    for (auto& f : filters_) f.set_measurement_sigma(sigma_mm);
}

void FilterBank::reset() noexcept {
    for (auto& f : filters_) f.reset();
    counts_ = {};
}

void FilterBank::update(const MarkerFrame& in, double dt_s, MarkerFrame* out,
                        Eigen::VectorXf* innovation, const std::vector<char>* veto,
                        const Eigen::VectorXd* extra_var) noexcept {
    const int n = std::min({markers(), in.size(), out->size()});
    const bool write_innov = innovation != nullptr && innovation->size() >= n;
    const int nv = veto ? std::min(n, static_cast<int>(veto->size())) : 0;
    for (int i = 0; i < n; ++i) {
        const SampleState s = in.state[static_cast<size_t>(i)];
        const bool meas = s == SampleState::Measured || s == SampleState::Filled;
        if (meas && i < nv && (*veto)[static_cast<size_t>(i)]) {
            const FilteredSample r = filters_[static_cast<size_t>(i)].veto(dt_s);
            out->P.row(i) = r.p.transpose();
            out->state[static_cast<size_t>(i)] = r.state;
            out->residual[i] = 0.0f;
            if (write_innov) (*innovation)[i] = 0.0f;
            ++counts_.rejected;
            ++counts_.vetoed;
            continue;
        }
        Eigen::Vector3d z;
        if (meas) z = in.P.row(i).transpose();
        const double extra = extra_var && i < extra_var->size() ? (*extra_var)[i] : 0.0;
        const FilteredSample r = filters_[static_cast<size_t>(i)].update(meas ? &z : nullptr, dt_s, extra);
        out->P.row(i) = r.p.transpose();
        // A filled input stays marked as filled once filtered: the monitor and the recorder
        // must not present an estimate as a measurement.
        out->state[static_cast<size_t>(i)] =
            s == SampleState::Filled && r.state == SampleState::Measured ? SampleState::Filled : r.state;
        out->residual[i] = meas ? in.residual[i] : 0.0f;
        if (write_innov) (*innovation)[i] = static_cast<float>(r.innovation_sigmas);
        switch (r.result) {
            case StepResult::Updated:
            case StepResult::Started: ++counts_.measured; break;
            case StepResult::Reacquired:
                ++counts_.measured;
                ++counts_.reacquired;
                break;
            case StepResult::Rejected: ++counts_.rejected; break;
            case StepResult::Predicted: ++counts_.predicted; break;
            case StepResult::Lost: ++counts_.occluded; break;
        }
    }
    out->index = in.index;
    out->source_time_s = in.source_time_s;
    out->receive_time_s = in.receive_time_s;
    out->timecode = in.timecode;
}

void FilterBank::lagged(MarkerFrame* out) const noexcept {
    if (options_.fixed_lag_frames == 0) return;
    const int n = std::min(markers(), out->size());
    for (int i = 0; i < n; ++i) {
        Eigen::Vector3d p;
        if (filters_[static_cast<size_t>(i)].lagged(&p)) {
            out->P.row(i) = p.transpose();
            out->state[static_cast<size_t>(i)] = SampleState::Measured;
        } else {
            out->state[static_cast<size_t>(i)] = SampleState::Occluded;
        }
    }
}

// ---------------------------------------------------------------------------------------

OfflineFilterStats filter_take(Take& take, const KalmanOptions& options, bool rts, const std::vector<int>& rows) {
    OfflineFilterStats stats;
    const int M = take.marker_count();
    const int T = static_cast<int>(take.frames.size());
    stats.rejected.assign(static_cast<size_t>(M), 0);
    if (T == 0 || M == 0) return stats;
    const double dt = take.rate_hz > 0 ? 1.0 / take.rate_hz : options.default_dt_s;
    KalmanOptions fo = options;
    fo.fixed_lag_frames = 0;
    const int n = fo.state_dim();

    Mat F, Q;
    model_matrices(fo.model, fo.process_noise, dt, &F, &Q);
    std::vector<State> xf(static_cast<size_t>(T)), xp(static_cast<size_t>(T));
    std::vector<Mat> Pf(static_cast<size_t>(T)), Pp(static_cast<size_t>(T));
    std::vector<char> valid(static_cast<size_t>(T)), restart(static_cast<size_t>(T));
    std::vector<SampleState> res(static_cast<size_t>(T));

    std::vector<char> selected(static_cast<size_t>(M), rows.empty() ? 1 : 0);
    for (int r : rows)
        if (r >= 0 && r < M) selected[static_cast<size_t>(r)] = 1;
    for (int m = 0; m < M; ++m) {
        if (!selected[static_cast<size_t>(m)]) continue;
        // The same step as MarkerKalman::update, keeping the whole history for the smoother.
        State x = State::Zero();
        Mat P = Mat::Zero();
        bool tracking = false;
        int gap = 0, consec = 0;
        const double r = fo.measurement_sigma_mm * fo.measurement_sigma_mm;
        for (int t = 0; t < T; ++t) {
            const MarkerFrame& f = take.frames[static_cast<size_t>(t)];
            const auto ts = static_cast<size_t>(t);
            const bool meas = m < f.size() && f.state[static_cast<size_t>(m)] == SampleState::Measured &&
                              f.P.row(m).allFinite();
            Eigen::Vector3d z = Eigen::Vector3d::Zero();
            if (meas) z = f.P.row(m).transpose();
            res[ts] = SampleState::Occluded;
            restart[ts] = 0;
            auto do_start = [&] {
                x.setZero();
                x.row(0) = z.transpose();
                P.setZero();
                P(0, 0) = r;
                P(1, 1) = fo.initial_velocity_sigma_mm_s * fo.initial_velocity_sigma_mm_s;
                if (n == 3) P(2, 2) = fo.initial_accel_sigma_mm_s2 * fo.initial_accel_sigma_mm_s2;
                tracking = true;
                gap = 0;
                consec = 0;
                xp[ts] = x;
                Pp[ts] = P;
                restart[ts] = 1;
            };
            if (!tracking) {
                if (meas) {
                    do_start();
                    res[ts] = SampleState::Measured;
                }
            } else {
                const State xpr = F * x;
                const Mat Ppr = F * P * F.transpose() + Q;
                xp[ts] = xpr;
                Pp[ts] = Ppr;
                if (!meas) {
                    ++gap;
                    if (gap > fo.max_predict_frames) {
                        tracking = false;
                    } else {
                        x = xpr;
                        P = Ppr;
                        res[ts] = SampleState::Predicted;
                    }
                } else {
                    const double S = Ppr(0, 0) + r;
                    const double S_gate = gate_variance(Ppr(0, 0), r, fo);
                    const Eigen::Vector3d nu = z - xpr.row(0).transpose();
                    const double d2 = nu.squaredNorm() / S_gate;
                    const double g = fo.gate_sigmas;
                    if (g > 0 && d2 > g * g) {
                        ++consec;
                        ++stats.rejected[static_cast<size_t>(m)];
                        if (fo.reacquire_after > 0 && consec >= fo.reacquire_after) {
                            // The rejected run was real motion: undo the rejections of this
                            // run (they are measurements of the new track) and restart here.
                            for (int b = t - 1, left = consec - 1; b >= 0 && left > 0; --b) {
                                if (take.frames[static_cast<size_t>(b)].state[static_cast<size_t>(m)] ==
                                    SampleState::Rejected) {
                                    take.frames[static_cast<size_t>(b)].state[static_cast<size_t>(m)] =
                                        SampleState::Measured;
                                    valid[static_cast<size_t>(b)] = 0;  // unsmoothed, raw
                                    --left;
                                    --stats.rejected[static_cast<size_t>(m)];
                                }
                            }
                            --stats.rejected[static_cast<size_t>(m)];
                            do_start();
                            res[ts] = SampleState::Measured;
                        } else {
                            ++gap;
                            x = xpr;
                            P = Ppr;
                            res[ts] = SampleState::Rejected;
                            take.frames[ts].state[static_cast<size_t>(m)] = SampleState::Rejected;
                        }
                    } else {
                        const Eigen::Vector3d K = Ppr.col(0) / S;
                        x = xpr + K * nu.transpose();
                        P = Ppr - K * Ppr.row(0);
                        P = 0.5 * (P + P.transpose());
                        gap = 0;
                        consec = 0;
                        res[ts] = SampleState::Measured;
                    }
                }
            }
            valid[ts] = tracking ? 1 : 0;
            xf[ts] = x;
            Pf[ts] = P;
        }
        // Backward pass over each tracked stretch.
        std::vector<State> xs(xf);
        if (rts) {
            for (int t = T - 2; t >= 0; --t) {
                const auto ts = static_cast<size_t>(t);
                if (!valid[ts] || !valid[ts + 1] || restart[ts + 1]) continue;
                const Mat G = smoother_gain(n, Pf[ts], F, Pp[ts + 1]);
                xs[ts] = xf[ts] + G * (xs[ts + 1] - xp[ts + 1]);
            }
        }
        for (int t = 0; t < T; ++t) {
            const auto ts = static_cast<size_t>(t);
            MarkerFrame& f = take.frames[ts];
            if (m >= f.size()) continue;
            if (res[ts] == SampleState::Measured && valid[ts] &&
                f.state[static_cast<size_t>(m)] == SampleState::Measured)
                f.P.row(m) = xs[ts].row(0);
        }
    }
    return stats;
}

}  // namespace mofrag::clean
