#include "synth/rbf.h"

#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <limits>

#include "core/error.h"

namespace mofrag::synth {

bool RbfOptions::valid(std::string* why) const {
    auto fail = [why](const char* m) {
        if (why) *why = m;
        return false;
    };
    if (!(shape > 0) || !std::isfinite(shape)) return fail("rbf shape must be > 0");
    if (margin < 2) return fail("rbf margin must be ≥ 2 samples");
    if (window < 2 * margin + 4) return fail("rbf window must be ≥ 2 × margin + 4 samples");
    return true;
}

namespace {

// Solves one window (samples lo..hi-1) and evaluates the queries qi (indices into query).
void solve_window(const Eigen::VectorXd& t, const Eigen::MatrixXd& values, int lo, int hi,
                  const Eigen::VectorXd& query, const std::vector<int>& qi, double shape,
                  Eigen::MatrixXd& out) {
    const int m = hi - lo;
    const int d = static_cast<int>(values.cols());
    if (m == 1) {
        for (int q : qi) out.row(q) = values.row(lo);
        return;
    }
    // Work in units of the smallest sample spacing h so φ and the polynomial block are O(1),
    // and take the shape c = shape × h: where warped samples crowd together the IMQ matrix
    // conditioning is set by c / (local spacing), so basing c on the densest part keeps every
    // window equally well conditioned (c from the mean spacing breaks down when a fragment is
    // compressed in one phone and stretched in the next).
    const double t0 = t[lo];
    double h = std::numeric_limits<double>::infinity();
    for (int j = lo + 1; j < hi; ++j) h = std::min(h, t[j] - t[j - 1]);
    Eigen::VectorXd x(m);
    for (int j = 0; j < m; ++j) x[j] = (t[lo + j] - t0) / h;
    Eigen::MatrixXd rhs = Eigen::MatrixXd::Zero(m + 2, d);
    rhs.topRows(m) = values.middleRows(lo, m);
    // Shape: among shape, shape/2 and shape/4 (× h) take the one with the smallest
    // leave-one-out error (Rippa's rule: e_i = coef_i / (A⁻¹)_ii) on the most varying
    // columns. Wide shapes are most accurate on smooth, evenly spread samples; narrower ones
    // stay well conditioned where a warp crowds samples or the motion has sharp turns.
    std::vector<int> probe;
    {
        Eigen::VectorXd var = (values.middleRows(lo, m).rowwise() - values.middleRows(lo, m).colwise().mean())
                                  .colwise().squaredNorm().transpose();
        std::vector<int> cols(static_cast<size_t>(d));
        for (int c = 0; c < d; ++c) cols[static_cast<size_t>(c)] = c;
        const int k = std::min(d, 6);
        std::partial_sort(cols.begin(), cols.begin() + k, cols.end(), [&](int a, int b) { return var[a] > var[b]; });
        probe.assign(cols.begin(), cols.begin() + k);
    }
    Eigen::MatrixXd A(m + 2, m + 2);
    auto assemble = [&](double c2) {
        A.setZero();
        for (int i = 0; i < m; ++i) {
            for (int j = 0; j < m; ++j) A(i, j) = 1.0 / std::sqrt((x[i] - x[j]) * (x[i] - x[j]) + c2);
            A(i, m) = A(m, i) = 1;
            A(i, m + 1) = A(m + 1, i) = x[i];
        }
    };
    double c2 = shape * shape;
    if (m >= 6) {
        double best_err = std::numeric_limits<double>::infinity();
        for (double s : {shape, 0.5 * shape, 0.25 * shape}) {
            assemble(s * s);
            // The saddle-point system is symmetric but indefinite, so LDLT does not apply.
            const Eigen::MatrixXd inv = Eigen::PartialPivLU<Eigen::MatrixXd>(A).inverse();
            double err = 0;
            for (int c : probe) {
                const Eigen::VectorXd coef = inv * rhs.col(c);
                for (int i = 0; i < m; ++i) err += std::pow(coef[i] / inv(i, i), 2);
            }
            if (std::isfinite(err) && err < best_err * 0.999) {
                best_err = err;
                c2 = s * s;
            }
        }
    }
    assemble(c2);
    // One LU factorisation serves every column.
    const Eigen::PartialPivLU<Eigen::MatrixXd> lu(A);
    auto phi = [c2](double r) { return 1.0 / std::sqrt(r * r + c2); };
    const Eigen::MatrixXd coef = lu.solve(rhs);
    const int nq = static_cast<int>(qi.size());
    Eigen::MatrixXd B(nq, m + 2);
    for (int a = 0; a < nq; ++a) {
        const double xq = (std::clamp(query[qi[static_cast<size_t>(a)]], t[0], t[t.size() - 1]) - t0) / h;
        for (int j = 0; j < m; ++j) B(a, j) = phi(xq - x[j]);
        B(a, m) = 1;
        B(a, m + 1) = xq;
    }
    const Eigen::MatrixXd r = B * coef;
    for (int a = 0; a < nq; ++a) {
        const int q = qi[static_cast<size_t>(a)];
        // A query that coincides with a sample returns the sample itself: the system
        // reproduces it to rounding anyway, this makes it bit-exact.
        const double tq = query[q];
        const auto it = std::lower_bound(t.data() + lo, t.data() + hi, tq);
        if (it != t.data() + hi && *it == tq) out.row(q) = values.row(static_cast<int>(it - t.data()));
        else out.row(q) = r.row(a);
    }
}

}  // namespace

Eigen::MatrixXd rbf_resample(const Eigen::VectorXd& t, const Eigen::MatrixXd& values,
                             const Eigen::VectorXd& query, const RbfOptions& options) {
    const int n = static_cast<int>(t.size());
    MOFRAG_ASSERT(n >= 1 && values.rows() == n);
    for (int j = 1; j < n; ++j) MOFRAG_ASSERT_MSG(t[j] > t[j - 1], "rbf sample times must increase");
    Eigen::MatrixXd out(query.size(), values.cols());
    if (query.size() == 0) return out;
    const int core = std::max(1, options.window - 2 * options.margin);
    const int windows = n <= options.window ? 1 : (n + core - 1) / core;
    std::vector<std::vector<int>> assigned(static_cast<size_t>(windows));
    for (int q = 0; q < query.size(); ++q) {
        if (windows == 1) {
            assigned[0].push_back(q);
            continue;
        }
        const double x = query[q];
        int left = static_cast<int>(std::upper_bound(t.data(), t.data() + n, x) - t.data()) - 1;
        left = std::clamp(left, 0, n - 1);
        assigned[static_cast<size_t>(std::min(windows - 1, left / core))].push_back(q);
    }
    for (int w = 0; w < windows; ++w) {
        if (assigned[static_cast<size_t>(w)].empty()) continue;
        int lo = 0, hi = n;
        if (windows > 1) {
            lo = std::max(0, w * core - options.margin);
            hi = std::min(n, (w + 1) * core + options.margin);
            if (w == windows - 1) lo = std::max(0, std::min(lo, n - options.window));
        }
        solve_window(t, values, lo, hi, query, assigned[static_cast<size_t>(w)], options.shape, out);
    }
    return out;
}

}  // namespace mofrag::synth
