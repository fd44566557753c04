#include "deform/retarget.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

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
    std::snprintf(buf, sizeof buf, "%s: the markers are not on the mesh (median distance %.3g mm; markers span %.3g mm, the mesh %.3g mm)",
                  mesh_name.c_str(), f.median_distance_mm, f.marker_extent_mm, f.mesh_extent_mm);
    std::string msg = buf;
    const double ratio = f.mesh_extent_mm > 0 ? f.marker_extent_mm / f.mesh_extent_mm : 0;
    for (const auto& [k, units] : {std::pair{10.0, "cm"}, std::pair{1000.0, "m"}, std::pair{0.1, "mm vs cm markers"}})
        if (ratio > 0.6 * k && ratio < 1.6 * k) {
            std::snprintf(buf, sizeof buf, "; the mesh looks %g× too small (in %s?): scale it, or use --retarget", k, units);
            msg += buf;
            throw UsageError(msg);
        }
    throw UsageError(msg + "; give the mesh in the markers' space and units, or use --retarget");
}

}  // namespace mofrag::deform
