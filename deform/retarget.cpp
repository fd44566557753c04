#include "deform/retarget.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "core/error.h"

namespace mofrag::deform {

namespace {

std::string mm(double x) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.3g", x);
    return buf;
}

// Centroid and RMS distance from it of the rows of P (#points × 3).
void centre_and_scale(const Positions& P, Eigen::Vector3d* c, double* s) {
    *c = P.colwise().mean().transpose();
    *s = std::sqrt((P.rowwise() - c->transpose()).rowwise().squaredNorm().mean());
}

// Why the source points cannot carry the warp, or "" when they can. X: the points centred and
// scaled to unit RMS radius (#points × 3); scale: that radius, mm.
std::string degenerate_source(const Positions& X, double scale) {
    const int n = static_cast<int>(X.rows());
    // Two equal points give two equal rows of the system. Relative to the spread: a point
    // 1e-9 of the RMS radius from another is the same point to double precision after cubing.
    constexpr double kSame = 1e-9;
    for (int i = 0; i < n; ++i)
        for (int j = i + 1; j < n; ++j)
            if ((X.row(i) - X.row(j)).norm() <= kSame)
                return "source points " + std::to_string(i) + " and " + std::to_string(j) + " are at the same place (" +
                       mm((X.row(i) - X.row(j)).norm() * scale) + " mm apart)";
    // The affine part needs the points to span 3-D: thickness = largest distance from the
    // best-fitting plane (through the centroid, normal = the least principal axis).
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> pca(X.transpose() * X / n);
    const Eigen::Vector3d normal = pca.eigenvectors().col(0);
    const double thickness = (X * normal).cwiseAbs().maxCoeff();
    const double width = std::sqrt(std::max(0.0, pca.eigenvalues()(1)));
    constexpr double kFlat = 1e-6;
    if (width <= kFlat)
        return "the source points are collinear (all within " + mm(thickness * scale) + " mm of a line " +
               mm(2 * std::sqrt(std::max(0.0, pca.eigenvalues()(2))) * scale) + " mm long)";
    if (thickness <= kFlat)
        return "the " + std::to_string(n) + " source points are coplanar (" + mm(thickness * scale) +
               " mm from one plane across a spread of " + mm(scale) +
               " mm RMS): the warp needs points off that plane";
    return "";
}

}  // namespace

RetargetWarp::RetargetWarp(const Positions& source, const Positions& target) {
    const int n = static_cast<int>(source.rows());
    if (target.rows() != n)
        throw Error("retarget: " + std::to_string(n) + " source points but " + std::to_string(target.rows()) +
                    " target points");
    if (n < 4) throw Error("retarget: need at least 4 labelled points (a 3-D affine part), got " + std::to_string(n));
    for (int i = 0; i < n; ++i) {
        if (!source.row(i).allFinite()) throw Error("retarget: source point " + std::to_string(i) + " is not finite");
        if (!target.row(i).allFinite()) throw Error("retarget: target point " + std::to_string(i) + " is not finite");
    }
    // Solved in centred coordinates scaled to unit RMS radius on both sides: takes in world
    // coordinates (~1 m from the origin, mm) otherwise mix kernel entries ~1e6 with ones in one
    // system and lose the affine part to rounding. The interpolant is the same function: the
    // cubic kernel and the affine part are closed under a similarity of either space.
    centre_and_scale(source, &src_c_, &src_s_);
    if (!(src_s_ > 0)) throw Error("retarget: all " + std::to_string(n) + " source points are at the same place");
    centre_and_scale(target, &dst_c_, &dst_s_);
    if (!(dst_s_ > 0)) dst_s_ = 1;  // all targets equal: a constant warp, still well posed
    S_ = (source.rowwise() - src_c_.transpose()) / src_s_;
    if (const std::string why = degenerate_source(S_, src_s_); !why.empty()) throw Error("retarget: " + why);
    Eigen::MatrixXd K = Eigen::MatrixXd::Zero(n + 4, n + 4);
    for (int i = 0; i < n; ++i) {
        for (int j = 0; j < n; ++j) {
            const double r = (S_.row(i) - S_.row(j)).norm();
            K(i, j) = r * r * r;
        }
        K(i, n) = K(n, i) = 1;
        for (int c = 0; c < 3; ++c) K(i, n + 1 + c) = K(n + 1 + c, i) = S_(i, c);
    }
    Eigen::MatrixXd rhs = Eigen::MatrixXd::Zero(n + 4, 3);
    rhs.topRows(n) = (target.rowwise() - dst_c_.transpose()) / dst_s_;
    Eigen::FullPivLU<Eigen::MatrixXd> lu(K);
    if (lu.rank() < n + 4)
        throw Error("retarget: the warp system is singular (rank " + std::to_string(lu.rank()) + " of " +
                    std::to_string(n + 4) + ") for these " + std::to_string(n) + " source points");
    const Eigen::MatrixXd X = lu.solve(rhs);
    if (!X.allFinite()) throw Error("retarget: the warp system has no finite solution");
    W_ = X.topRows(n);
    b_ = X.row(n).transpose();
    A_ = X.bottomRows(3).transpose();
}

Eigen::Vector3d RetargetWarp::apply(const Eigen::Vector3d& x) const noexcept {
    const Eigen::Vector3d u = (x - src_c_) / src_s_;
    Eigen::Vector3d y = A_ * u + b_;
    for (Eigen::Index i = 0; i < S_.rows(); ++i) {
        const double r = (u - S_.row(i).transpose()).norm();
        y += r * r * r * W_.row(i).transpose();
    }
    return dst_c_ + dst_s_ * y;
}

void RetargetWarp::apply(const Positions& in, Positions& out) const noexcept {
    if (out.rows() != in.rows()) out.resize(in.rows(), 3);
    for (Eigen::Index i = 0; i < in.rows(); ++i) out.row(i) = apply(Eigen::Vector3d(in.row(i).transpose())).transpose();
}

MeshFit mesh_fit(const Mesh& mesh, const Positions& rest) {
    MeshFit f;
    if (mesh.V.rows() == 0) return f;
    std::vector<double> d;
    Eigen::Vector3d lo = Eigen::Vector3d::Constant(INFINITY), hi = -lo;
    for (Eigen::Index i = 0; i < rest.rows(); ++i) {
        if (!rest.row(i).allFinite()) continue;
        const Eigen::Vector3d x = rest.row(i).transpose();
        lo = lo.cwiseMin(x);
        hi = hi.cwiseMax(x);
        d.push_back(std::sqrt((mesh.V.rowwise() - x.transpose()).rowwise().squaredNorm().minCoeff()));
    }
    if (d.empty()) return f;
    std::nth_element(d.begin(), d.begin() + static_cast<std::ptrdiff_t>(d.size() / 2), d.end());
    f.median_distance_mm = d[d.size() / 2];
    f.marker_extent_mm = (hi - lo).norm();
    f.mesh_extent_mm = (mesh.V.colwise().maxCoeff() - mesh.V.colwise().minCoeff()).norm();
    return f;
}

void check_markers_on_mesh(const Mesh& mesh, const Positions& rest, const std::string& mesh_name) {
    const MeshFit f = mesh_fit(mesh, rest);
    if (!(f.median_distance_mm > 0.1 * f.marker_extent_mm)) return;
    char buf[512];
    std::snprintf(buf, sizeof buf, "the markers are not on the mesh (median distance %.3g mm; markers span %.3g mm, the mesh %.3g mm)",
                  f.median_distance_mm, f.marker_extent_mm, f.mesh_extent_mm);
    std::string msg = buf;
    const double ratio = f.mesh_extent_mm > 0 ? f.marker_extent_mm / f.mesh_extent_mm : 0;
    for (const auto& [k, units] : {std::pair{10.0, "cm"}, std::pair{1000.0, "m"}, std::pair{0.1, "mm vs cm markers"}})
        if (ratio > 0.6 * k && ratio < 1.6 * k) {
            std::snprintf(buf, sizeof buf, "; the mesh looks %g× too small (in %s?): scale it, or use --retarget", k, units);
            msg += buf;
            throw FormatError(mesh_name, msg);
        }
    throw FormatError(mesh_name, msg + "; give the mesh in the markers' space and units, or use --retarget");
}

}  // namespace mofrag::deform
