#pragma once
// Bounded least squares as a box-constrained convex quadratic program:
//   minimise wᵀ Q w − 2 cᵀ w  subject to  lo ≤ w ≤ hi (per variable),
// Q symmetric positive definite (n × n). Projected Gauss–Seidel sweeps, warm-started from
// the given w, find the active set; the free variables are then solved exactly (Cholesky of
// Q on the free set), and the result is accepted when it satisfies the optimality (KKT)
// conditions, so the answer is the exact minimiser and not an iterate.
#include <Eigen/Core>
#include <string>
#include <vector>

namespace mofrag::solve {

/// Settings of box_qp.
struct BoxQpOptions {
    int sweeps_per_round = 30;   ///< Gauss–Seidel sweeps before each exact step
    int max_rounds = 20;         ///< exact steps tried at most
    double tolerance = 1e-7;     ///< sweeps stop when no variable moves more than this
    bool valid(std::string* why) const;
};

/// What one box_qp call did.
struct BoxQpResult {
    int sweeps = 0;        ///< Gauss–Seidel sweeps run
    int rounds = 0;        ///< exact steps tried
    bool exact = false;    ///< the KKT conditions hold at the returned w (to rounding)
    int free_count = 0;    ///< variables strictly inside their bounds
};

/// Scratch for box_qp, sized once for n variables (box_qp then never allocates).
struct BoxQpWorkspace {
    Eigen::MatrixXd L;         ///< n × n Cholesky factor of Q on the free set (top-left block)
    Eigen::VectorXd rhs, x, g; ///< n
    std::vector<int> free;     ///< n
    explicit BoxQpWorkspace(int n = 0) { resize(n); }
    void resize(int n);
};

/// Solves the box QP. Q: n × n, c, lo, hi, w: n (w: the start on entry, the solution on exit;
/// it is first clamped into the box). Needs lo ≤ hi and Q with a positive diagonal. Never
/// allocates when `ws` was sized for n; never throws.
BoxQpResult box_qp(const Eigen::MatrixXd& Q, const Eigen::VectorXd& c, const Eigen::VectorXd& lo,
                   const Eigen::VectorXd& hi, Eigen::VectorXd& w, BoxQpWorkspace& ws,
                   const BoxQpOptions& options = {}) noexcept;

}  // namespace mofrag::solve
