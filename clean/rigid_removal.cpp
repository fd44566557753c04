#include "clean/rigid_removal.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cctype>
#include <cmath>
#include <numeric>

#include "core/error.h"
#include "core/rigid_alignment.h"

namespace mofrag::clean {

const char* pose_status_name(PoseStatus s) {
    switch (s) {
        case PoseStatus::Jig: return "jig";
        case PoseStatus::Degraded: return "degraded";
        case PoseStatus::Held: return "held";
        case PoseStatus::None: return "none";
    }
    return "none";
}

bool weighted_rigid_fit(const Eigen::Ref<const Eigen::Matrix3Xd>& a,
                        const Eigen::Ref<const Eigen::Matrix3Xd>& b, const double* w,
                        Eigen::Isometry3d* T) noexcept {
    const std::optional<Eigen::Isometry3d> fit = rigid_alignment(a, b, w);
    if (fit) *T = *fit;
    return fit.has_value();
}

bool RigidOptions::valid(std::string* why) const {
    auto fail = [&](const std::string& m) {
        if (why) *why = m;
        return false;
    };
    if (min_jig < 3) return fail("rigid: min_jig must be >= 3");
    if (jig.size() + stable.size() > static_cast<size_t>(RigidStabilizer::kMaxFit))
        return fail("rigid: at most 64 jig + stable markers");
    if (!(stable_weight >= 0)) return fail("rigid: stable_weight must be >= 0");
    if (!(huber_mm > 0)) return fail("rigid: huber_mm must be > 0");
    if (irls_iterations < 0 || irls_iterations > 50) return fail("rigid: irls_iterations must be in [0, 50]");
    if (!(max_rms_mm > 0)) return fail("rigid: max_rms_mm must be > 0");
    if (!(gate_sigmas >= 0) || !std::isfinite(gate_sigmas)) return fail("rigid: gate_sigmas must be >= 0");
    if (gate_sigmas > 0 && gate_sigmas < 2) return fail("rigid: gate_sigmas below 2 would reject ordinary noise");
    if (!(gate_floor_mm > 0)) return fail("rigid: gate_floor_mm must be > 0");
    for (int r : jig)
        if (r < 0) return fail("rigid: negative jig row");
    for (int r : stable)
        if (r < 0) return fail("rigid: negative stable row");
    return true;
}

RigidStabilizer::RigidStabilizer(int markers, const RigidOptions& options)
    : options_(options), markers_(markers) {
    auto keep = [&](std::vector<int>& rows) {
        std::vector<int> out;
        for (int r : rows)
            if (r >= 0 && r < markers && std::find(out.begin(), out.end(), r) == out.end()) out.push_back(r);
        rows = out;
    };
    keep(options_.jig);
    keep(options_.stable);
    // A row cannot be both.
    std::erase_if(options_.stable, [&](int r) {
        return std::find(options_.jig.begin(), options_.jig.end(), r) != options_.jig.end();
    });
    if (options_.jig.size() > static_cast<size_t>(kMaxFit)) options_.jig.resize(kMaxFit);
    if (options_.jig.size() + options_.stable.size() > static_cast<size_t>(kMaxFit))
        options_.stable.resize(static_cast<size_t>(kMaxFit) - options_.jig.size());
    reference_ = Positions::Zero(markers, 3);
    known_.assign(static_cast<size_t>(markers), 0);
    noise_var_.assign(static_cast<size_t>(markers), options_.gate_floor_mm * options_.gate_floor_mm);
    outlier_.assign(static_cast<size_t>(markers), 0);
}

void RigidStabilizer::set_reference(const Positions& P, const std::vector<SampleState>& state) {
    const int n = std::min<int>({markers_, static_cast<int>(P.rows()), static_cast<int>(state.size())});
    std::fill(known_.begin(), known_.end(), 0);
    int jig_known = 0;
    for (int i = 0; i < n; ++i) {
        if (!has_position(state[static_cast<size_t>(i)]) || !P.row(i).allFinite()) continue;
        reference_.row(i) = P.row(i);
        known_[static_cast<size_t>(i)] = 1;
    }
    for (int r : options_.jig) jig_known += known_[static_cast<size_t>(r)];
    has_reference_ = jig_known >= 3;
    has_last_ = false;
    last_.setIdentity();
}

bool RigidStabilizer::try_reference(const MarkerFrame& in) noexcept {
    int visible = 0;
    for (int r : options_.jig)
        if (r < in.size() && in.valid(r) && in.P.row(r).allFinite()) ++visible;
    // Wait for the whole jig unless it is never going to be complete; min_jig is the floor.
    if (visible < static_cast<int>(options_.jig.size()) || visible < options_.min_jig) return false;
    std::fill(known_.begin(), known_.end(), 0);
    auto take_row = [&](int r) {
        if (r < in.size() && in.valid(r) && in.P.row(r).allFinite()) {
            reference_.row(r) = in.P.row(r);
            known_[static_cast<size_t>(r)] = 1;
        }
    };
    for (int r : options_.jig) take_row(r);
    for (int r : options_.stable) take_row(r);
    has_reference_ = true;
    return true;
}

RigidResult RigidStabilizer::estimate(const MarkerFrame& in) noexcept {
    RigidResult res;
    if (!has_reference_) try_reference(in);
    if (!has_reference_) {
        res.status = PoseStatus::None;
        return res;
    }
    int k = 0, jig = 0, stable = 0;
    auto add = [&](int r, double w) {
        if (r >= in.size() || !known_[static_cast<size_t>(r)] || !in.valid(r) || !in.P.row(r).allFinite()) return false;
        a_.col(k) = reference_.row(r).transpose();
        b_.col(k) = in.P.row(r).transpose();
        base_w_[static_cast<size_t>(k)] = w;
        row_[static_cast<size_t>(k)] = r;
        ++k;
        return true;
    };
    for (int r : options_.jig) jig += add(r, 1.0) ? 1 : 0;
    for (int r : options_.stable) stable += add(r, options_.stable_weight > 0 ? options_.stable_weight : 0.0) ? 1 : 0;
    res.jig_used = jig;
    const bool gated = options_.gate_sigmas > 0;
    if (gated) {
        for (int r : options_.jig) outlier_[static_cast<size_t>(r)] = 0;
        for (int r : options_.stable) outlier_[static_cast<size_t>(r)] = 0;
    }
    // The consistency gate leaves inconsistent jig samples out (base weight 0) before the
    // status is decided, so a bad band sample never pulls the pose.
    int jig_in = jig;
    if (gated && jig >= 3) {
        jig_in = trim_jig(jig);
        res.jig_outliers = jig - jig_in;
    }

    auto hold = [&] {
        res.status = has_last_ ? PoseStatus::Held : PoseStatus::None;
        res.pose = last_;
        res.stable_used = 0;
        res.rms_mm = 0;
        return res;
    };

    PoseStatus status;
    if (jig_in >= options_.min_jig) {
        status = PoseStatus::Jig;
    } else {
        // Below the jig minimum the stable face markers carry the pose at full weight.
        for (int i = jig; i < k; ++i) base_w_[static_cast<size_t>(i)] = 1.0;
        if (jig_in + (k - jig) < 3) return hold();
        status = PoseStatus::Degraded;
    }
    Eigen::Isometry3d T;
    // First fit: jig alone when it suffices (robust start), else everything. The consistency
    // gate has just fitted the whole jig when every sample passed: that is this fit.
    if (gated && status == PoseStatus::Jig && trim_all_kept_ && jig_in == jig) {
        T = trim_all_fit_;
    } else {
        for (int i = 0; i < k; ++i) w_[static_cast<size_t>(i)] = (status == PoseStatus::Jig && i >= jig) ? 0.0 : base_w_[static_cast<size_t>(i)];
        if (!weighted_rigid_fit(a_.leftCols(k), b_.leftCols(k), w_.data(), &T)) return hold();
    }
    if (gated && status == PoseStatus::Jig) {
        // Stable face markers far from where the jig's pose puts them (a ghost, a swap, a
        // raised brow) leave the refinement.
        const double g2 = options_.gate_sigmas * options_.gate_sigmas;
        for (int i = jig; i < k; ++i) {
            const auto r = static_cast<size_t>(row_[static_cast<size_t>(i)]);
            if ((T * a_.col(i) - b_.col(i)).squaredNorm() > g2 * noise_var_[r]) {
                base_w_[static_cast<size_t>(i)] = 0;
                outlier_[r] = 1;
                --stable;
            }
        }
    }
    const int iters = (stable > 0 || status == PoseStatus::Degraded) ? options_.irls_iterations : 0;
    for (int it = 0; it < iters; ++it) {
        for (int i = 0; i < k; ++i) {
            const double r = (T * a_.col(i) - b_.col(i)).norm();
            const double h = options_.huber_mm;
            w_[static_cast<size_t>(i)] = base_w_[static_cast<size_t>(i)] * (r <= h ? 1.0 : h / r);
        }
        Eigen::Isometry3d T2;
        if (!weighted_rigid_fit(a_.leftCols(k), b_.leftCols(k), w_.data(), &T2)) break;
        T = T2;
    }
    double ss = 0, jss = 0;
    int used = 0;
    for (int i = 0; i < k; ++i) {
        if (!(base_w_[static_cast<size_t>(i)] > 0)) continue;
        const double r2 = (T * a_.col(i) - b_.col(i)).squaredNorm();
        ss += r2;
        ++used;
        if (i < jig) jss += r2;
    }
    res.rms_mm = used > 0 ? std::sqrt(ss / used) : 0;
    res.jig_rms_mm = jig_in > 0 ? std::sqrt(jss / jig_in) : 0;
    res.stable_used = stable;
    if (!(res.rms_mm <= options_.max_rms_mm)) {
        RigidResult h = hold();
        h.jig_used = jig;
        return h;
    }
    if (gated) track_residual_noise(T, k);
    res.pose = T;
    res.status = status;
    last_ = T;
    has_last_ = true;
    return res;
}

int RigidStabilizer::trim_jig(int jig) noexcept {
    // Least trimmed squares over the jig: the whole set, else every subset without one, else
    // without two markers; a subset counts only if all its members pass the gate, and the
    // winner is the one whose fit leaves the most jig samples (members or not) inside the
    // gate, then the smallest sum of normalised squared residuals. The gate is in units of
    // each marker's own residual noise, so fast head motion (which a rigid fit absorbs
    // entirely) can never make a band sample an outlier.
    const double g2 = options_.gate_sigmas * options_.gate_sigmas;
    std::uint64_t best_mask = 0;
    int best_count = 0;
    double best_score = 0;
    trim_all_kept_ = false;
    auto evaluate = [&](std::uint64_t used) {
        for (int i = 0; i < jig; ++i) w_[static_cast<size_t>(i)] = (used >> i) & 1u ? 1.0 : 0.0;
        Eigen::Isometry3d T;
        if (!weighted_rigid_fit(a_.leftCols(jig), b_.leftCols(jig), w_.data(), &T)) return;
        if (used == (jig >= 64 ? ~std::uint64_t{0} : (std::uint64_t{1} << jig) - 1)) trim_all_fit_ = T;
        std::uint64_t in = 0;
        int count = 0;
        double score = 0;
        for (int i = 0; i < jig; ++i) {
            const double d2 = (T * a_.col(i) - b_.col(i)).squaredNorm() /
                              noise_var_[static_cast<size_t>(row_[static_cast<size_t>(i)])];
            if (d2 <= g2) {
                in |= std::uint64_t{1} << i;
                ++count;
                score += d2;
            } else if ((used >> i) & 1u) {
                return;  // a member of the subset fails its own fit: not consistent
            }
        }
        if (count > best_count || (count == best_count && score < best_score)) {
            best_mask = in;
            best_count = count;
            best_score = score;
        }
    };
    const std::uint64_t all = jig >= 64 ? ~std::uint64_t{0} : (std::uint64_t{1} << jig) - 1;
    evaluate(all);
    // Subsets only for a band of ordinary size (≤ 16 markers: at most 120 fits, and only on
    // frames with an outlier).
    if (best_count < jig && jig <= 16) {
        for (int a = 0; a < jig && jig - 1 >= 3; ++a) evaluate(all & ~(std::uint64_t{1} << a));
        if (best_count < jig - 1 && jig - 2 >= 3)
            for (int a = 0; a < jig; ++a)
                for (int b = a + 1; b < jig; ++b)
                    evaluate(all & ~(std::uint64_t{1} << a) & ~(std::uint64_t{1} << b));
    }
    if (best_count < 3) best_mask = 0;
    trim_all_kept_ = best_count == jig && jig >= 3;
    int kept = 0;
    for (int i = 0; i < jig; ++i) {
        if ((best_mask >> i) & 1u) {
            ++kept;
            continue;
        }
        base_w_[static_cast<size_t>(i)] = 0;
        outlier_[static_cast<size_t>(row_[static_cast<size_t>(i)])] = 1;
    }
    return kept;
}

void RigidStabilizer::track_residual_noise(const Eigen::Isometry3d& T, int k) noexcept {
    // Running per-axis residual variance of every fitted marker (about 50 frames of memory).
    // Residuals are clipped at 3 sigmas so a one-frame glitch barely moves the estimate, while
    // a marker that is steadily less rigid than the floor (skin under a band marker) still
    // raises its own gate within a few dozen frames.
    constexpr double alpha = 0.02, clip2 = 9.0;
    const double floor2 = options_.gate_floor_mm * options_.gate_floor_mm;
    for (int i = 0; i < k; ++i) {
        double& v = noise_var_[static_cast<size_t>(row_[static_cast<size_t>(i)])];
        const double r2 = std::min((T * a_.col(i) - b_.col(i)).squaredNorm(), clip2 * v);
        v = std::max(floor2, (1 - alpha) * v + alpha * r2 / 3.0);
    }
}

RigidResult RigidStabilizer::update(const MarkerFrame& in, MarkerFrame* out) noexcept {
    const RigidResult res = estimate(in);
    const int n = std::min(in.size(), out->size());
    out->index = in.index;
    out->source_time_s = in.source_time_s;
    out->receive_time_s = in.receive_time_s;
    out->timecode = in.timecode;
    if (res.status == PoseStatus::None) {
        for (int i = 0; i < n; ++i) {
            out->P.row(i) = in.P.row(i);
            out->state[static_cast<size_t>(i)] = in.state[static_cast<size_t>(i)];
            out->residual[i] = in.residual[i];
        }
        return res;
    }
    const Eigen::Isometry3d inv = res.pose.inverse(Eigen::Isometry);
    const Eigen::Matrix3d R = inv.linear();
    const Eigen::Vector3d t = inv.translation();
    for (int i = 0; i < n; ++i) {
        out->P.row(i) = (R * in.P.row(i).transpose() + t).transpose();
        out->state[static_cast<size_t>(i)] = in.state[static_cast<size_t>(i)];
        out->residual[i] = in.residual[i];
    }
    return res;
}

// ---------------------------------------------------------------------------------------

std::vector<int> jig_rows_by_name(const MarkerLayout& layout) {
    std::vector<int> rows = layout.indices_in(MarkerGroup::Jig);
    if (!rows.empty()) return rows;
    for (int i = 0; i < layout.size(); ++i) {
        std::string n = layout[i].name;
        std::transform(n.begin(), n.end(), n.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
        // Vicon subject prefixes ("Subject:root-1") are skipped.
        if (auto c = n.rfind(':'); c != std::string::npos) n = n.substr(c + 1);
        if (n.starts_with("root") || n.starts_with("jig") || n.starts_with("head")) rows.push_back(i);
    }
    return rows;
}

namespace {

bool sample_ok(const MarkerFrame& f, int r) {
    return r < f.size() && f.valid(r) && f.P.row(r).allFinite();
}

// Rigid fit from reference rows to the frame's rows; false if < 3 visible or degenerate.
bool jig_pose(const MarkerFrame& f, const Positions& ref, const std::vector<char>& known,
              const std::vector<int>& jig, Eigen::Isometry3d* T) {
    std::vector<int> use;
    for (int r : jig)
        if (known[static_cast<size_t>(r)] && sample_ok(f, r)) use.push_back(r);
    if (use.size() < 3) return false;
    Eigen::Matrix3Xd a(3, use.size()), b(3, use.size());
    for (size_t i = 0; i < use.size(); ++i) {
        a.col(static_cast<Eigen::Index>(i)) = ref.row(use[i]).transpose();
        b.col(static_cast<Eigen::Index>(i)) = f.P.row(use[i]).transpose();
    }
    const std::optional<Eigen::Isometry3d> fit = rigid_alignment(a, b, nullptr);
    if (!fit) return false;
    *T = *fit;
    return true;
}

int first_full_jig_frame(const Take& take, const std::vector<int>& jig, int min_jig) {
    int best = -1, best_count = 0;
    for (size_t t = 0; t < take.frames.size(); ++t) {
        int c = 0;
        for (int r : jig) c += sample_ok(take.frames[t], r) ? 1 : 0;
        if (c == static_cast<int>(jig.size())) return static_cast<int>(t);
        if (c >= min_jig && c > best_count) {
            best = static_cast<int>(t);
            best_count = c;
        }
    }
    return best;
}

}  // namespace

std::vector<int> least_moving_rows(const Take& take, const std::vector<int>& jig, int count,
                                   const std::vector<int>& exclude) {
    const int M = take.marker_count();
    if (jig.size() < 3 || count <= 0) return {};
    const int r0 = first_full_jig_frame(take, jig, 3);
    if (r0 < 0) return {};
    Positions ref = take.frames[static_cast<size_t>(r0)].P;
    std::vector<char> known(static_cast<size_t>(M), 0);
    for (int r : jig) known[static_cast<size_t>(r)] = sample_ok(take.frames[static_cast<size_t>(r0)], r) ? 1 : 0;
    std::vector<Eigen::Vector3d> sum(static_cast<size_t>(M), Eigen::Vector3d::Zero()), sq(sum);
    std::vector<int> n(static_cast<size_t>(M), 0);
    int posed = 0;
    for (const auto& f : take.frames) {
        Eigen::Isometry3d T;
        if (!jig_pose(f, ref, known, jig, &T)) continue;
        ++posed;
        const Eigen::Isometry3d inv = T.inverse(Eigen::Isometry);
        for (int i = 0; i < std::min(M, f.size()); ++i) {
            if (!sample_ok(f, i)) continue;
            const Eigen::Vector3d h = inv * Eigen::Vector3d(f.P.row(i).transpose());
            sum[static_cast<size_t>(i)] += h;
            sq[static_cast<size_t>(i)] += h.cwiseProduct(h);
            ++n[static_cast<size_t>(i)];
        }
    }
    std::vector<std::pair<double, int>> sd;
    for (int i = 0; i < M; ++i) {
        if (std::find(jig.begin(), jig.end(), i) != jig.end()) continue;
        if (std::find(exclude.begin(), exclude.end(), i) != exclude.end()) continue;
        const int c = n[static_cast<size_t>(i)];
        if (c < std::max(3, posed / 2)) continue;
        const Eigen::Vector3d mean = sum[static_cast<size_t>(i)] / c;
        const double var = (sq[static_cast<size_t>(i)] / c - mean.cwiseProduct(mean)).sum();
        sd.emplace_back(std::sqrt(std::max(0.0, var)), i);
    }
    std::sort(sd.begin(), sd.end());
    std::vector<int> rows;
    for (size_t i = 0; i < sd.size() && static_cast<int>(rows.size()) < count; ++i) rows.push_back(sd[i].second);
    std::sort(rows.begin(), rows.end());
    return rows;
}

std::vector<int> rigid_set_by_distance(const Take& take, double tol_mm) {
    const int M = take.marker_count();
    if (M < 3 || take.frames.empty()) return {};
    // Two passes: the mean distance, then the spread of the distances within 3 mm of it
    // (spikes and swaps would otherwise dominate the variance of a rigid pair).
    Eigen::MatrixXd mean = Eigen::MatrixXd::Zero(M, M), s1 = mean, s2 = mean, cnt = mean;
    std::vector<int> vis;
    for (int pass = 0; pass < 2; ++pass) {
        s1.setZero();
        s2.setZero();
        cnt.setZero();
        for (const auto& f : take.frames) {
            vis.clear();
            for (int i = 0; i < std::min(M, f.size()); ++i)
                if (sample_ok(f, i)) vis.push_back(i);
            for (size_t a = 0; a < vis.size(); ++a)
                for (size_t b = a + 1; b < vis.size(); ++b) {
                    const double d = (f.P.row(vis[a]) - f.P.row(vis[b])).norm();
                    if (pass == 1 && std::abs(d - mean(vis[a], vis[b])) > 3.0) continue;
                    s1(vis[a], vis[b]) += d;
                    s2(vis[a], vis[b]) += d * d;
                    cnt(vis[a], vis[b]) += 1;
                }
        }
        if (pass == 0)
            for (int a = 0; a < M; ++a)
                for (int b = a + 1; b < M; ++b) mean(a, b) = cnt(a, b) > 0 ? s1(a, b) / cnt(a, b) : 0;
    }
    const double min_count = std::max(3.0, 0.1 * static_cast<double>(take.frames.size()));
    Eigen::MatrixXd sd = Eigen::MatrixXd::Constant(M, M, 1e30);
    for (int a = 0; a < M; ++a)
        for (int b = a + 1; b < M; ++b) {
            if (cnt(a, b) < min_count) continue;
            const double m = s1(a, b) / cnt(a, b);
            const double v = std::max(0.0, s2(a, b) / cnt(a, b) - m * m);
            // Markers on top of each other are not a useful rigid set.
            if (m < 1.0) continue;
            sd(a, b) = sd(b, a) = std::sqrt(v);
        }
    // Greedy clique growth from every seed; keep the largest (ties: smallest mean spread).
    std::vector<int> best;
    double best_spread = 1e30;
    for (int seed = 0; seed < M; ++seed) {
        std::vector<int> set{seed};
        while (true) {
            int pick = -1;
            double pick_cost = 1e30;
            for (int c = 0; c < M; ++c) {
                if (std::find(set.begin(), set.end(), c) != set.end()) continue;
                double worst = 0, sum = 0;
                for (int s : set) {
                    worst = std::max(worst, sd(c, s));
                    sum += sd(c, s);
                }
                if (worst < tol_mm && sum < pick_cost) {
                    pick = c;
                    pick_cost = sum;
                }
            }
            if (pick < 0) break;
            set.push_back(pick);
        }
        if (set.size() < 3) continue;
        double spread = 0;
        int pairs = 0;
        for (size_t a = 0; a < set.size(); ++a)
            for (size_t b = a + 1; b < set.size(); ++b) {
                spread += sd(set[a], set[b]);
                ++pairs;
            }
        spread /= std::max(1, pairs);
        if (set.size() > best.size() || (set.size() == best.size() && spread < best_spread)) {
            best = set;
            best_spread = spread;
        }
    }
    std::sort(best.begin(), best.end());
    return best;
}

StabilizeReport stabilize_take(Take& take, const RigidOptions& options) {
    StabilizeReport rep;
    const int M = take.marker_count();
    std::string why;
    if (!options.valid(&why)) throw UsageError(why);
    RigidStabilizer probe(M, options);
    const std::vector<int>& jig = probe.options().jig;
    const std::vector<int>& stable = probe.options().stable;
    if (jig.size() < 3)
        throw UsageError("stabilize: need at least 3 jig markers, have " + std::to_string(jig.size()));
    const int r0 = first_full_jig_frame(take, jig, options.min_jig);
    if (r0 < 0)
        throw Error("stabilize: no frame shows at least " + std::to_string(options.min_jig) + " of the " +
                    std::to_string(jig.size()) + " jig markers (all occluded?)");
    rep.reference_frame = r0;

    // Mean head-space shape: align every frame to the current estimate, average, repeat.
    const MarkerFrame& f0 = take.frames[static_cast<size_t>(r0)];
    Positions ref = f0.P;
    std::vector<char> known(static_cast<size_t>(M), 0);
    for (int r : jig) known[static_cast<size_t>(r)] = sample_ok(f0, r) ? 1 : 0;
    std::vector<int> rows = jig;
    rows.insert(rows.end(), stable.begin(), stable.end());
    for (int pass = 0; pass < 2; ++pass) {
        Positions sum = Positions::Zero(M, 3);
        std::vector<int> n(static_cast<size_t>(M), 0);
        for (const auto& f : take.frames) {
            Eigen::Isometry3d T;
            if (!jig_pose(f, ref, known, jig, &T)) continue;
            const Eigen::Isometry3d inv = T.inverse(Eigen::Isometry);
            for (int r : rows) {
                if (!sample_ok(f, r)) continue;
                sum.row(r) += (inv * Eigen::Vector3d(f.P.row(r).transpose())).transpose();
                ++n[static_cast<size_t>(r)];
            }
        }
        Positions mean = ref;
        std::vector<char> known2(static_cast<size_t>(M), 0);
        for (int r : rows)
            if (n[static_cast<size_t>(r)] > 0) {
                mean.row(r) = sum.row(r) / n[static_cast<size_t>(r)];
                known2[static_cast<size_t>(r)] = 1;
            }
        // Keep the head frame at the reference frame: map the mean jig onto frame r0's jig.
        Eigen::Isometry3d A;
        if (jig_pose(f0, mean, known2, jig, &A)) {
            for (int r : rows)
                if (known2[static_cast<size_t>(r)]) mean.row(r) = (A * Eigen::Vector3d(mean.row(r).transpose())).transpose();
        }
        ref = mean;
        known = known2;
    }
    std::vector<SampleState> st(static_cast<size_t>(M), SampleState::Occluded);
    for (int r : rows)
        if (known[static_cast<size_t>(r)]) st[static_cast<size_t>(r)] = SampleState::Measured;

    RigidStabilizer stab(M, options);
    stab.set_reference(ref, st);
    rep.frames.reserve(take.frames.size());
    std::vector<double> rms;
    double jig_sum = 0;
    std::int64_t jig_n = 0;
    for (auto& f : take.frames) {
        MarkerFrame out = f;
        const RigidResult r = stab.update(f, &out);
        f = std::move(out);
        rep.frames.push_back(r);
        switch (r.status) {
            case PoseStatus::Jig:
                ++rep.jig_frames;
                jig_sum += r.jig_rms_mm;
                ++jig_n;
                break;
            case PoseStatus::Degraded: ++rep.degraded_frames; break;
            case PoseStatus::Held: ++rep.held_frames; break;
            case PoseStatus::None: ++rep.none_frames; break;
        }
        if (r.status == PoseStatus::Jig || r.status == PoseStatus::Degraded) rms.push_back(r.rms_mm);
    }
    if (!rms.empty()) {
        rep.rms_mean_mm = std::accumulate(rms.begin(), rms.end(), 0.0) / static_cast<double>(rms.size());
        std::sort(rms.begin(), rms.end());
        rep.rms_max_mm = rms.back();
        rep.rms_p95_mm = rms[std::min(rms.size() - 1, static_cast<size_t>(0.95 * static_cast<double>(rms.size())))];
    }
    rep.jig_rms_mean_mm = jig_n > 0 ? jig_sum / static_cast<double>(jig_n) : 0;
    return rep;
}

}  // namespace mofrag::clean
