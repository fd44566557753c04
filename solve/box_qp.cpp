#include "solve/box_qp.h"

#include <algorithm>
#include <cmath>
#include <string>

namespace mofrag::solve {

bool BoxQpOptions::valid(std::string* why) const {
    auto fail = [&](const char* m) {
        if (why) *why = m;
        return false;
    };
    if (sweeps_per_round < 1) return fail("box QP: sweeps_per_round must be at least 1");
    if (max_rounds < 1) return fail("box QP: max_rounds must be at least 1");
    if (!(tolerance > 0)) return fail("box QP: tolerance must be positive");
    return true;
}

void BoxQpWorkspace::resize(int n) {
    L.resize(n, n);
    rhs.resize(n);
    x.resize(n);
    g.resize(n);
    free.resize(static_cast<size_t>(n));
}

namespace {

// One projected Gauss–Seidel sweep; returns the largest change of a variable.
double sweep(const Eigen::MatrixXd& Q, const Eigen::VectorXd& c, const Eigen::VectorXd& lo, const Eigen::VectorXd& hi,
             Eigen::VectorXd& w) noexcept {
    const Eigen::Index n = w.size();
    double moved = 0;
    for (Eigen::Index i = 0; i < n; ++i) {
        const double r = c[i] - Q.col(i).dot(w) + Q(i, i) * w[i];
        const double v = std::clamp(r / Q(i, i), lo[i], hi[i]);
        moved = std::max(moved, std::abs(v - w[i]));
        w[i] = v;
    }
    return moved;
}

// In-place Cholesky of the top-left m × m block of L (lower triangle); false if not positive definite.
bool cholesky(Eigen::MatrixXd& L, int m) noexcept {
    for (int j = 0; j < m; ++j) {
        double d = L(j, j);
        for (int k = 0; k < j; ++k) d -= L(j, k) * L(j, k);
        if (!(d > 0)) return false;
        d = std::sqrt(d);
        L(j, j) = d;
        for (int i = j + 1; i < m; ++i) {
            double s = L(i, j);
            for (int k = 0; k < j; ++k) s -= L(i, k) * L(j, k);
            L(i, j) = s / d;
        }
    }
    return true;
}

// Solves (L Lᵀ) x = b on the top-left m block, b in x on entry.
void cholesky_solve(const Eigen::MatrixXd& L, int m, Eigen::VectorXd& x) noexcept {
    for (int i = 0; i < m; ++i) {
        double s = x[i];
        for (int k = 0; k < i; ++k) s -= L(i, k) * x[k];
        x[i] = s / L(i, i);
    }
    for (int i = m - 1; i >= 0; --i) {
        double s = x[i];
        for (int k = i + 1; k < m; ++k) s -= L(k, i) * x[k];
        x[i] = s / L(i, i);
    }
}

}  // namespace

BoxQpResult box_qp(const Eigen::MatrixXd& Q, const Eigen::VectorXd& c, const Eigen::VectorXd& lo,
                   const Eigen::VectorXd& hi, Eigen::VectorXd& w, BoxQpWorkspace& ws,
                   const BoxQpOptions& options) noexcept {
    BoxQpResult res;
    const int n = static_cast<int>(w.size());
    for (int i = 0; i < n; ++i) w[i] = std::clamp(w[i], lo[i], hi[i]);
    if (n == 0) {
        res.exact = true;
        return res;
    }
    // Scale of the gradient for the KKT test: rounding in Q w − c is relative to these.
    const double scale = Q.diagonal().cwiseAbs().maxCoeff() + c.cwiseAbs().maxCoeff();
    const double kkt_tol = 1e-9 * std::max(scale, 1e-300);
    for (int round = 0; round < options.max_rounds; ++round) {
        for (int s = 0; s < options.sweeps_per_round; ++s) {
            ++res.sweeps;
            if (sweep(Q, c, lo, hi, w) < options.tolerance) break;
        }
        ++res.rounds;
        // Exact step on the free set (variables strictly inside the box).
        int m = 0;
        for (int i = 0; i < n; ++i)
            if (w[i] > lo[i] && w[i] < hi[i]) ws.free[static_cast<size_t>(m++)] = i;
        for (int a = 0; a < m; ++a) {
            const int i = ws.free[static_cast<size_t>(a)];
            for (int b = 0; b <= a; ++b) ws.L(a, b) = Q(i, ws.free[static_cast<size_t>(b)]);
            double r = c[i];
            for (int j = 0; j < n; ++j)
                if (!(w[j] > lo[j] && w[j] < hi[j])) r -= Q(i, j) * w[j];
            ws.x[a] = r;
        }
        if (!cholesky(ws.L, m)) continue;
        cholesky_solve(ws.L, m, ws.x);
        // Move towards the exact free solution as far as the box allows (the whole way when
        // it is inside).
        double t = 1;
        for (int a = 0; a < m; ++a) {
            const int i = ws.free[static_cast<size_t>(a)];
            const double step = ws.x[a] - w[i];
            if (ws.x[a] > hi[i]) t = std::min(t, (hi[i] - w[i]) / step);
            if (ws.x[a] < lo[i]) t = std::min(t, (lo[i] - w[i]) / step);
        }
        for (int a = 0; a < m; ++a) {
            const int i = ws.free[static_cast<size_t>(a)];
            w[i] = std::clamp(w[i] + t * (ws.x[a] - w[i]), lo[i], hi[i]);
        }
        if (t < 1) continue;
        // KKT: a variable at its lower bound has a gradient pushing it down (g ≥ 0), at its
        // upper bound pushing it up (g ≤ 0); free variables have g = 0 by construction.
        ws.g.noalias() = Q * w;
        ws.g -= c;
        bool ok = true;
        for (int i = 0; i < n && ok; ++i) {
            if (w[i] > lo[i] && w[i] < hi[i]) continue;
            if (w[i] <= lo[i] && ws.g[i] < -kkt_tol) ok = false;
            if (w[i] >= hi[i] && ws.g[i] > kkt_tol) ok = false;
        }
        if (ok) {
            res.exact = true;
            res.free_count = m;
            return res;
        }
    }
    for (int i = 0; i < n; ++i) res.free_count += (w[i] > lo[i] && w[i] < hi[i]) ? 1 : 0;
    return res;
}

}  // namespace mofrag::solve
