#include "clean/gap_fill.h"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>

#include "clean/rigid_removal.h"

namespace mofrag::clean {

const char* fill_method_name(FillMethod m) {
    switch (m) {
        case FillMethod::None: return "none";
        case FillMethod::Dct: return "dct";
        case FillMethod::Pca: return "pca";
        case FillMethod::Auto: return "auto";
    }
    return "none";
}

std::optional<FillMethod> fill_method_from_name(const std::string& name) {
    for (auto m : {FillMethod::None, FillMethod::Dct, FillMethod::Pca, FillMethod::Auto})
        if (name == fill_method_name(m)) return m;
    return std::nullopt;
}

const char* fill_skip_name(FillSkip s) {
    switch (s) {
        case FillSkip::None: return "";
        case FillSkip::Excluded: return "excluded";
        case FillSkip::LowCoverage: return "coverage";
    }
    return "";
}

bool GapFillOptions::valid(std::string* why) const {
    auto fail = [&](const char* m) {
        if (why) *why = m;
        return false;
    };
    if (max_gap < 1) return fail("fill: max_gap must be >= 1 frame");
    if (!(dct_cutoff_hz > 0)) return fail("fill: dct_cutoff_hz must be > 0");
    if (dct_context < 0) return fail("fill: dct_context must be >= 0");
    if (!(pca_variance > 0 && pca_variance <= 1)) return fail("fill: pca_variance must be in (0, 1]");
    if (pca_max_components < 1) return fail("fill: pca_max_components must be >= 1");
    if (pca_window < 0) return fail("fill: pca_window must be >= 0");
    if (pca_min_train < 3) return fail("fill: pca_min_train must be >= 3");
    if (cv_trials < 0 || cv_trials > 8) return fail("fill: cv_trials must be in [0, 8]");
    for (int r : rigid_rows)
        if (r < 0) return fail("fill: negative rigid row");
    if (!(min_coverage >= 0 && min_coverage <= 1)) return fail("fill: min_coverage must be in [0, 1]");
    for (int r : exclude_rows)
        if (r < 0) return fail("fill: negative excluded row");
    return true;
}

std::vector<Gap> find_gaps(const Take& take, int marker) {
    std::vector<Gap> gaps;
    const int T = static_cast<int>(take.frames.size());
    int start = -1;
    for (int t = 0; t <= T; ++t) {
        bool missing = false;
        if (t < T) {
            const MarkerFrame& f = take.frames[static_cast<size_t>(t)];
            missing = marker >= f.size() || !f.valid(marker) || !f.P.row(marker).allFinite();
        }
        if (missing && start < 0) start = t;
        if (!missing && start >= 0) {
            gaps.push_back({marker, start, t - start});
            start = -1;
        }
    }
    return gaps;
}

GapFiller::GapFiller(const Take& take, const GapFillOptions& options) : o_(options) {
    T_ = static_cast<int>(take.frames.size());
    M_ = take.marker_count();
    rate_ = take.rate_hz > 0 ? take.rate_hz : 100;
    cap_ = Eigen::MatrixXd::Zero(T_, 3 * M_);
    valid_ = decltype(valid_)::Zero(T_, M_);
    for (int t = 0; t < T_; ++t) {
        const MarkerFrame& f = take.frames[static_cast<size_t>(t)];
        for (int i = 0; i < std::min(M_, f.size()); ++i) {
            if (!f.valid(i) || !f.P.row(i).allFinite()) continue;
            cap_.block(t, 3 * i, 1, 3) = f.P.row(i);
            valid_(t, i) = 1;
        }
    }
    donor_.assign(static_cast<size_t>(M_), 1);
    for (int i = 0; i < M_; ++i)
        if (T_ > 0 && valid_.col(i).cast<int>().sum() < o_.min_coverage * T_) donor_[static_cast<size_t>(i)] = 0;
    for (int r : o_.exclude_rows)
        if (r < M_) donor_[static_cast<size_t>(r)] = 0;
    has_pose_.assign(static_cast<size_t>(T_), 0);
    pose_.assign(static_cast<size_t>(T_), Eigen::Isometry3d::Identity());
    std::vector<int> rig;
    for (int r : o_.rigid_rows)
        if (r < M_) rig.push_back(r);
    if (rig.size() < 3) return;
    // Reference: the frame showing the most rigid markers (first of them).
    int ref = -1, best = 2;
    for (int t = 0; t < T_; ++t) {
        int c = 0;
        for (int r : rig) c += valid_(t, r);
        if (c > best) {
            best = c;
            ref = t;
            if (c == static_cast<int>(rig.size())) break;
        }
    }
    if (ref < 0) return;
    head_ = Eigen::MatrixXd::Zero(T_, 3 * M_);
    Eigen::Matrix3Xd a(3, rig.size()), b(3, rig.size());
    std::vector<double> w(rig.size());
    for (int t = 0; t < T_; ++t) {
        int k = 0;
        for (size_t j = 0; j < rig.size(); ++j) {
            const int r = rig[j];
            const bool ok = valid_(t, r) && valid_(ref, r);
            a.col(static_cast<Eigen::Index>(j)) = cap_.block(ref, 3 * r, 1, 3).transpose();
            b.col(static_cast<Eigen::Index>(j)) = cap_.block(t, 3 * r, 1, 3).transpose();
            w[j] = ok ? 1.0 : 0.0;
            k += ok;
        }
        if (k < 3) continue;
        Eigen::Isometry3d P;
        if (!weighted_rigid_fit(a, b, w.data(), &P)) continue;
        pose_[static_cast<size_t>(t)] = P;
        has_pose_[static_cast<size_t>(t)] = 1;
        const Eigen::Isometry3d inv = P.inverse(Eigen::Isometry);
        for (int i = 0; i < M_; ++i)
            if (valid_(t, i))
                head_.block(t, 3 * i, 1, 3) = (inv * Eigen::Vector3d(cap_.block(t, 3 * i, 1, 3).transpose())).transpose();
    }
}

void GapFiller::hide(const Gap& g) {
    for (int t = std::max(0, g.start); t < std::min(T_, g.start + g.length); ++t) valid_(t, g.marker) = 0;
}

void GapFiller::restore(const Gap& g) {
    // Only samples that had data when copied come back (positions were never overwritten).
    for (int t = std::max(0, g.start); t < std::min(T_, g.start + g.length); ++t) valid_(t, g.marker) = 1;
}

Eigen::Vector3d GapFiller::position(int frame, int marker) const {
    return cap_.block(frame, 3 * marker, 1, 3).transpose();
}

bool GapFiller::head_pose_through(int a, int b) const {
    if (head_.size() == 0) return false;
    for (int t = std::max(0, a); t < std::min(T_, b); ++t)
        if (!has_pose_[static_cast<size_t>(t)]) return false;
    return true;
}

std::optional<Eigen::MatrixX3d> GapFiller::dct(const Gap& g) const {
    const int a = g.start, len = g.length, m = g.marker;
    if (a <= 0 || a + len >= T_ || len <= 0) return std::nullopt;  // needs data on both sides
    const int C = o_.dct_context > 0 ? o_.dct_context : std::clamp(len, 20, 100);
    const int lo = std::max(0, a - C), hi = std::min(T_, a + len + C);
    const int n = hi - lo;
    int before = 0, after = 0;
    for (int t = lo; t < a; ++t) before += valid_(t, m);
    for (int t = a + len; t < hi; ++t) after += valid_(t, m);
    if (before < 2 || after < 2) return std::nullopt;
    // Garcia's DCT-PLS minimises Σ w|y − z|² + s|Dy|² with D the second difference whose
    // reflective-boundary form the DCT-II diagonalises: Dᵀ D = Cᵀ Λ² C with
    // Λₖ = 2 − 2 cos(kπ/n). With 0/1 weights and a short window the exact minimiser is a
    // banded solve of (W + s A²) y = W z, A the reflective-boundary Laplacian.
    const double fc = std::min(o_.dct_cutoff_hz, 0.45 * rate_);
    const double lam_c = 2 - 2 * std::cos(2 * M_PI * fc / rate_);
    const double s = 1.0 / (lam_c * lam_c);
    Eigen::MatrixXd A = Eigen::MatrixXd::Zero(n, n);
    for (int i = 0; i < n; ++i) {
        A(i, i) = (i == 0 || i == n - 1) ? 1 : 2;
        if (i > 0) A(i, i - 1) = -1;
        if (i + 1 < n) A(i, i + 1) = -1;
    }
    Eigen::MatrixXd K = s * (A * A);
    Eigen::MatrixX3d rhs = Eigen::MatrixX3d::Zero(n, 3);
    for (int i = 0; i < n; ++i) {
        const int t = lo + i;
        if (!valid_(t, m)) continue;
        K(i, i) += 1;
        rhs.row(i) = cap_.block(t, 3 * m, 1, 3);
    }
    Eigen::LLT<Eigen::MatrixXd> llt(K);
    if (llt.info() != Eigen::Success) return std::nullopt;
    const Eigen::MatrixX3d y = llt.solve(rhs);
    if (!y.allFinite()) return std::nullopt;
    return Eigen::MatrixX3d(y.middleRows(a - lo, len));
}

std::optional<Eigen::MatrixX3d> GapFiller::pca(const Gap& g) const {
    const int a = g.start, len = g.length, m = g.marker;
    const int b = a + len;  // first frame after the gap
    if (len <= 0) return std::nullopt;
    const bool head = head_pose_through(a, b);
    const Eigen::MatrixXd& D = head ? head_ : cap_;
    auto usable = [&](int t, int i) { return valid_(t, i) && (!head || has_pose_[static_cast<size_t>(t)]); };

    std::vector<int> donors;
    for (int i = 0; i < M_; ++i) {
        if (i == m || !donor_[static_cast<size_t>(i)]) continue;
        bool ok = true;
        for (int t = a; t < b && ok; ++t) ok = valid_(t, i);
        if (ok) donors.push_back(i);
    }
    if (donors.empty()) return std::nullopt;
    const int lo = o_.pca_window > 0 ? std::max(0, a - o_.pca_window) : 0;
    const int hi = o_.pca_window > 0 ? std::min(T_, b + o_.pca_window) : T_;
    std::vector<int> train;
    auto collect = [&] {
        train.clear();
        for (int t = lo; t < hi; ++t) {
            if (t >= a && t < b) continue;
            if (!usable(t, m)) continue;
            bool ok = true;
            for (int d : donors)
                if (!valid_(t, d)) {
                    ok = false;
                    break;
                }
            if (ok) train.push_back(t);
        }
    };
    collect();
    while (static_cast<int>(train.size()) < o_.pca_min_train && donors.size() > 1) {
        // Drop the donor that is missing most often where the target is present.
        int worst = -1, worst_missing = -1;
        for (size_t j = 0; j < donors.size(); ++j) {
            int miss = 0;
            for (int t = lo; t < hi; ++t)
                if ((t < a || t >= b) && usable(t, m) && !valid_(t, donors[j])) ++miss;
            if (miss > worst_missing) {
                worst_missing = miss;
                worst = static_cast<int>(j);
            }
        }
        donors.erase(donors.begin() + worst);
        collect();
    }
    if (static_cast<int>(train.size()) < o_.pca_min_train) return std::nullopt;

    const int nd = static_cast<int>(donors.size());
    const int dx = 3 * nd, dim = dx + 3;
    const int n = static_cast<int>(train.size());
    Eigen::MatrixXd Z(n, dim);
    for (int r = 0; r < n; ++r) {
        const int t = train[static_cast<size_t>(r)];
        for (int j = 0; j < nd; ++j) Z.block(r, 3 * j, 1, 3) = D.block(t, 3 * donors[static_cast<size_t>(j)], 1, 3);
        Z.block(r, dx, 1, 3) = D.block(t, 3 * m, 1, 3);
    }
    const Eigen::RowVectorXd mu = Z.colwise().mean();
    Z.rowwise() -= mu;
    const Eigen::MatrixXd cov = (Z.transpose() * Z) / n;
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(cov);
    if (es.info() != Eigen::Success) return std::nullopt;
    const Eigen::VectorXd ev = es.eigenvalues().reverse().cwiseMax(0.0);
    const double total = ev.sum();
    if (!(total > 0)) return std::nullopt;
    int k = 0;
    double acc = 0;
    const int kmax = std::min({o_.pca_max_components, dx, n - 1});
    while (k < kmax && acc < o_.pca_variance * total) acc += ev(k++);
    k = std::max(1, k);
    const Eigen::MatrixXd V = es.eigenvectors().rowwise().reverse().leftCols(k);
    const Eigen::MatrixXd Vx = V.topRows(dx), Vy = V.bottomRows(3);
    // Ridge keeps components that live mostly in the target from blowing up.
    const Eigen::MatrixXd G = Vx.transpose() * Vx + 1e-3 * Eigen::MatrixXd::Identity(k, k);
    const Eigen::LDLT<Eigen::MatrixXd> gs(G);
    auto predict = [&](int t) -> Eigen::RowVector3d {
        Eigen::VectorXd x(dx);
        for (int j = 0; j < nd; ++j) x.segment(3 * j, 3) = D.block(t, 3 * donors[static_cast<size_t>(j)], 1, 3).transpose();
        x -= mu.head(dx).transpose();
        const Eigen::VectorXd c = gs.solve(Vx.transpose() * x);
        return (mu.tail(3).transpose() + Vy * c).transpose();
    };
    auto donors_at = [&](int t) {
        if (t < 0 || t >= T_ || !usable(t, m)) return false;
        for (int d : donors)
            if (!valid_(t, d)) return false;
        return true;
    };
    // Offsets between data and prediction just outside the gap (mean of up to 3 frames).
    auto edge_offset = [&](int from, int step, Eigen::RowVector3d* e) {
        Eigen::RowVector3d sum = Eigen::RowVector3d::Zero();
        int c = 0;
        for (int t = from; c < 3 && t >= 0 && t < T_ && std::abs(t - from) < 6; t += step) {
            if (!donors_at(t)) break;
            sum += D.block(t, 3 * m, 1, 3) - predict(t);
            ++c;
        }
        if (c == 0) return false;
        *e = sum / c;
        return true;
    };
    Eigen::RowVector3d e0, e1;
    const bool h0 = edge_offset(a - 1, -1, &e0), h1 = edge_offset(b, +1, &e1);
    if (!h0 && h1) e0 = e1;
    if (h0 && !h1) e1 = e0;
    if (!h0 && !h1) e0 = e1 = Eigen::RowVector3d::Zero();
    Eigen::MatrixX3d out(len, 3);
    for (int i = 0; i < len; ++i) {
        const int t = a + i;
        const double alpha = static_cast<double>(i + 1) / (len + 1);
        Eigen::RowVector3d y = predict(t) + (1 - alpha) * e0 + alpha * e1;
        if (head) y = (pose_[static_cast<size_t>(t)] * Eigen::Vector3d(y.transpose())).transpose();
        out.row(i) = y;
    }
    if (!out.allFinite()) return std::nullopt;
    return out;
}

GapFiller::Choice GapFiller::choose(const Gap& g) {
    const int len = g.length, m = g.marker;
    double err_dct = 0, err_pca = 0;
    int trials = 0;
    auto clean_stretch = [&](int s) {
        if (s - 1 < 0 || s + len >= T_) return false;
        for (int t = s - 1; t <= s + len; ++t)
            if (!valid_(t, m)) return false;
        return true;
    };
    auto try_at = [&](int s) {
        const Gap trial{m, s, len};
        hide(trial);
        const auto d = dct(trial), p = pca(trial);
        restore(trial);
        if (!d && !p) return false;
        auto err = [&](const std::optional<Eigen::MatrixX3d>& e) {
            if (!e) return std::numeric_limits<double>::infinity();
            double sum = 0;
            for (int i = 0; i < len; ++i) sum += (e->row(i).transpose() - position(s + i, m)).norm();
            return sum / len;
        };
        err_dct += err(d);
        err_pca += err(p);
        ++trials;
        return true;
    };
    const int span = 3 * len + 10;
    for (int side = 0; side < 2 && trials < o_.cv_trials; ++side) {
        for (int off = 3; off < span; ++off) {
            const int s = side == 0 ? g.start - len - off : g.start + len + off;
            if (clean_stretch(s) && try_at(s)) break;
        }
    }
    // A second round further out when one side had no room.
    for (int off = span; trials < o_.cv_trials && off < 3 * span; ++off) {
        const int s = (off % 2 == 0) ? g.start - len - off : g.start + len + off;
        if (clean_stretch(s)) try_at(s);
    }
    Choice c;
    c.trials = trials;
    c.err_dct = trials > 0 ? err_dct / trials : 0;
    c.err_pca = trials > 0 ? err_pca / trials : 0;
    return c;
}

std::optional<Eigen::MatrixX3d> GapFiller::estimate(const Gap& g, FillMethod method, FillMethod* chosen) {
    if (g.marker < 0 || g.marker >= M_ || g.length <= 0 || g.start < 0 || g.start + g.length > T_) return std::nullopt;
    switch (method) {
        case FillMethod::None: return std::nullopt;
        case FillMethod::Dct:
            if (chosen) *chosen = FillMethod::Dct;
            return dct(g);
        case FillMethod::Pca:
            if (chosen) *chosen = FillMethod::Pca;
            return pca(g);
        case FillMethod::Auto: {
            const Choice c = choose(g);
            auto d = dct(g);
            auto p = pca(g);
            if (!d && !p) return std::nullopt;
            if (!d || !p) {
                if (chosen) *chosen = d ? FillMethod::Dct : FillMethod::Pca;
                return d ? d : p;
            }
            double wd, wp;
            if (c.trials == 0) {
                // No room to cross-validate: short gaps follow the trajectory, long ones the face.
                wd = g.length <= 10 ? 1 : 0;
                wp = 1 - wd;
            } else if (!std::isfinite(c.err_dct) || c.err_dct > 3 * c.err_pca) {
                wd = 0;
                wp = 1;
            } else if (!std::isfinite(c.err_pca) || c.err_pca > 3 * c.err_dct) {
                wd = 1;
                wp = 0;
            } else {
                const double ed = std::max(c.err_dct, 1e-6), ep = std::max(c.err_pca, 1e-6);
                wd = 1 / (ed * ed);
                wp = 1 / (ep * ep);
            }
            if (chosen) *chosen = wp > wd ? FillMethod::Pca : FillMethod::Dct;
            return Eigen::MatrixX3d((wd * *d + wp * *p) / (wd + wp));
        }
    }
    return std::nullopt;
}

GapFillReport fill_gaps(Take& take, const GapFillOptions& options) {
    GapFillReport rep;
    const int M = take.marker_count();
    rep.markers.assign(static_cast<size_t>(M), {});
    if (take.frames.empty() || M == 0) return rep;
    GapFiller filler(take, options);
    const int T = static_cast<int>(take.frames.size());
    for (int m = 0; m < M; ++m) {
        MarkerFillStats& st = rep.markers[static_cast<size_t>(m)];
        const std::vector<Gap> gaps = find_gaps(take, m);
        std::int64_t missing = 0;
        for (const Gap& g : gaps) missing += g.length;
        st.coverage = static_cast<double>(T - missing) / T;
        if (std::find(options.exclude_rows.begin(), options.exclude_rows.end(), m) != options.exclude_rows.end())
            st.skipped = FillSkip::Excluded;
        else if (st.coverage < options.min_coverage)
            st.skipped = FillSkip::LowCoverage;
        for (const Gap& g : gaps) {
            ++st.gaps_found;
            st.samples_missing += g.length;
            if (options.method == FillMethod::None || st.skipped != FillSkip::None) continue;
            if (g.length > options.max_gap || g.length >= T) {
                ++st.too_long;
                continue;
            }
            const bool edge = g.start == 0 || g.start + g.length == T;
            if (edge && !options.fill_edges) {
                ++st.unfillable;
                continue;
            }
            FillMethod method = options.method;
            if (edge) method = FillMethod::Pca;  // no two-sided data for the DCT fill
            FillMethod used = method;
            const auto est = filler.estimate(g, method, &used);
            if (!est) {
                ++st.unfillable;
                continue;
            }
            for (int i = 0; i < g.length; ++i) {
                MarkerFrame& f = take.frames[static_cast<size_t>(g.start + i)];
                f.P.row(m) = est->row(i);
                f.state[static_cast<size_t>(m)] = SampleState::Filled;
                f.residual[m] = 0;
            }
            ++st.gaps_filled;
            st.samples_filled += g.length;
            (used == FillMethod::Pca ? st.filled_pca : st.filled_dct)++;
        }
        rep.gaps_found += st.gaps_found;
        rep.gaps_filled += st.gaps_filled;
        rep.samples_filled += st.samples_filled;
    }
    return rep;
}

}  // namespace mofrag::clean
