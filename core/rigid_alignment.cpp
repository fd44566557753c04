#include "core/rigid_alignment.h"

#include <Eigen/SVD>
#include <cmath>

namespace mofrag {

namespace {

// Both public forms share this: `a(i)`, `b(i)` give point i as a Vector3d, `w(i)` its weight.
// Only fixed-size Eigen types, so nothing here allocates.
template <class A, class B, class W>
std::optional<Eigen::Isometry3d> align(Eigen::Index n, const A& a, const B& b, const W& w) noexcept {
    auto usable = [&](Eigen::Index i) {
        const double wi = w(i);
        return std::isfinite(wi) && wi > 0 && a(i).allFinite() && b(i).allFinite();
    };
    double sw = 0;
    int used = 0;
    Eigen::Vector3d ca = Eigen::Vector3d::Zero(), cb = Eigen::Vector3d::Zero();
    for (Eigen::Index i = 0; i < n; ++i) {
        if (!usable(i)) continue;
        const double wi = w(i);
        ++used;
        sw += wi;
        ca += wi * a(i);
        cb += wi * b(i);
    }
    if (used < 3 || !(sw > 0) || !std::isfinite(sw)) return std::nullopt;
    ca /= sw;
    cb /= sw;
    // Centred first: points far from the origin (world coordinates) keep their precision.
    Eigen::Matrix3d H = Eigen::Matrix3d::Zero();
    for (Eigen::Index i = 0; i < n; ++i) {
        if (!usable(i)) continue;
        H += w(i) * (a(i) - ca) * (b(i) - cb).transpose();
    }
    if (!H.allFinite()) return std::nullopt;
    const Eigen::JacobiSVD<Eigen::Matrix3d> svd(H, Eigen::ComputeFullU | Eigen::ComputeFullV);
    const Eigen::Vector3d s = svd.singularValues();
    // Repeated points give H = 0; collinear ones a rank-1 H (singular values are squared
    // spreads, so 1e-9 is a thickness of ~3e-5 of the extent).
    if (!(s(0) > 0) || s(1) < 1e-9 * s(0)) return std::nullopt;
    Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
    if ((svd.matrixV() * svd.matrixU().transpose()).determinant() < 0) D(2, 2) = -1;
    const Eigen::Matrix3d R = svd.matrixV() * D * svd.matrixU().transpose();
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = R;
    T.translation() = cb - R * ca;
    return T;
}

}  // namespace

std::optional<Eigen::Isometry3d> rigid_alignment(const Eigen::MatrixX3d& from, const Eigen::MatrixX3d& to,
                                                 const Eigen::VectorXd& weights) {
    const Eigen::Index n = from.rows();
    if (to.rows() != n || (weights.size() != 0 && weights.size() != n)) return std::nullopt;
    const bool ones = weights.size() == 0;
    return align(
        n, [&](Eigen::Index i) -> Eigen::Vector3d { return from.row(i).transpose(); },
        [&](Eigen::Index i) -> Eigen::Vector3d { return to.row(i).transpose(); },
        [&](Eigen::Index i) { return ones ? 1.0 : weights[i]; });
}

std::optional<Eigen::Isometry3d> rigid_alignment(const Eigen::Ref<const Eigen::Matrix3Xd>& from,
                                                 const Eigen::Ref<const Eigen::Matrix3Xd>& to,
                                                 const double* weights) noexcept {
    const Eigen::Index n = from.cols();
    if (to.cols() != n) return std::nullopt;
    return align(
        n, [&](Eigen::Index i) -> Eigen::Vector3d { return from.col(i); },
        [&](Eigen::Index i) -> Eigen::Vector3d { return to.col(i); },
        [&](Eigen::Index i) { return weights ? weights[i] : 1.0; });
}

}  // namespace mofrag
