#pragma once
// Retargeting (§5.1): a volume warp from the source actor's rest markers to labelled points on
// a target mesh, computed once and re-applied to every frame.
#include <Eigen/Core>

#include <string>

#include "core/marker_frame.h"
#include "core/mesh.h"

namespace mofrag::deform {

/// f: R³ → R³, f(x) = Σ w_i |x − s_i|³ + A x + b, interpolating f(s_i) = t_i (with
/// Σ w_i = 0, Σ w_i s_iᵀ = 0). Solved and applied in centred coordinates scaled to unit RMS
/// radius, so the result does not depend on where the points sit: f is equivariant under
/// similarities, f_{G s, H t}(G x) = H f_{s, t}(x) for any rotation + translation + scale G of
/// the source space and H of the target space.
class RetargetWarp {
public:
    /// source: #points × 3 mm (actor rest, capture space); target: #points × 3 mm (target mesh
    /// space), same rows. Throws Error naming the problem: different counts, < 4 points, a
    /// non-finite point, two source points at the same place, or source points that are
    /// collinear or coplanar (with the measured distance from the plane).
    RetargetWarp(const Positions& source, const Positions& target);
    /// Warps one point (mm, source space → target space).
    Eigen::Vector3d apply(const Eigen::Vector3d& x) const noexcept;
    /// Warps every row of in (#rows × 3) into out (same shape; must not alias in). No allocation
    /// when out already has the right size.
    void apply(const Positions& in, Positions& out) const noexcept;
    int point_count() const { return static_cast<int>(S_.rows()); }

private:
    Eigen::Vector3d src_c_, dst_c_;   ///< centroids of the source and target points, mm
    double src_s_ = 1, dst_s_ = 1;    ///< their RMS distances from the centroids, mm
    Positions S_;                     ///< #points × 3 centres, centred and scaled
    Eigen::MatrixX3d W_;              ///< #points × 3 kernel weights (scaled coordinates)
    Eigen::Matrix3d A_;               ///< affine part (scaled coordinates)
    Eigen::Vector3d b_;
};

/// How well rest markers sit on a mesh.
struct MeshFit {
    double median_distance_mm = 0;  ///< median over markers of the distance to the nearest vertex
    double marker_extent_mm = 0;    ///< bounding-box diagonal of the markers
    double mesh_extent_mm = 0;      ///< bounding-box diagonal of the mesh
};
/// Measures `rest` (#markers × 3, finite rows only) against `mesh` (same space).
MeshFit mesh_fit(const Mesh& mesh, const Positions& rest);

/// Throws FormatError (a data error: the mesh and the markers disagree; `mesh_name` is its
/// path) when the markers do not sit on the mesh (median distance to the nearest vertex above
/// 10 % of the markers' extent): one line naming both extents and, when their ratio is near a
/// power of ten, the likely unit mix-up (e.g. a mesh in cm for mm markers).
void check_markers_on_mesh(const Mesh& mesh, const Positions& rest, const std::string& mesh_name);

}  // namespace mofrag::deform
