#include "deform/retarget.h"

#include <Eigen/Dense>

#include "core/error.h"

namespace mofrag::deform {

RetargetWarp::RetargetWarp(const Positions& source, const Positions& target) : S_(source) {
    const int n = static_cast<int>(source.rows());
    if (target.rows() != n) throw Error("retarget: source and target point counts differ");
    if (n < 4) throw Error("retarget: need at least 4 labelled target points, got " + std::to_string(n));
    if (!source.allFinite() || !target.allFinite()) throw Error("retarget: a point is not finite");
    Eigen::MatrixXd K = Eigen::MatrixXd::Zero(n + 4, n + 4);
    for (int i = 0; i < n; ++i) {
        for (int j = 0; j < n; ++j) {
            const double r = (source.row(i) - source.row(j)).norm();
            K(i, j) = r * r * r;
        }
        K(i, n) = K(n, i) = 1;
        for (int c = 0; c < 3; ++c) K(i, n + 1 + c) = K(n + 1 + c, i) = source(i, c);
    }
    Eigen::MatrixXd rhs = Eigen::MatrixXd::Zero(n + 4, 3);
    rhs.topRows(n) = target;
    Eigen::FullPivLU<Eigen::MatrixXd> lu(K);
    if (lu.rank() < n + 4) throw Error("retarget: the source points are coplanar or repeated");
    const Eigen::MatrixXd X = lu.solve(rhs);
    if (!X.allFinite()) throw Error("retarget: warp system is singular");
    W_ = X.topRows(n);
    b_ = X.row(n).transpose();
    A_ = X.bottomRows(3).transpose();
}

Eigen::Vector3d RetargetWarp::apply(const Eigen::Vector3d& x) const noexcept {
    Eigen::Vector3d y = A_ * x + b_;
    for (Eigen::Index i = 0; i < S_.rows(); ++i) {
        const double r = (x - S_.row(i).transpose()).norm();
        y += r * r * r * W_.row(i).transpose();
    }
    return y;
}

void RetargetWarp::apply(const Positions& in, Positions& out) const noexcept {
    if (out.rows() != in.rows()) out.resize(in.rows(), 3);
    for (Eigen::Index i = 0; i < in.rows(); ++i) out.row(i) = apply(Eigen::Vector3d(in.row(i).transpose())).transpose();
}

}  // namespace mofrag::deform
