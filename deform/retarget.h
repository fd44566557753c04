#pragma once
// Retargeting (§5.1): a volume warp from the source actor's rest markers to labelled points on
// a target mesh, computed once and re-applied to every frame.
#include <Eigen/Core>

#include "core/marker_frame.h"

namespace mofrag::deform {

/// f: R³ → R³, f(x) = Σ w_i |x − s_i|³ + A x + b, interpolating f(s_i) = t_i.
class RetargetWarp {
public:
    /// source: #points × 3 mm (actor rest, capture space); target: #points × 3 mm (target mesh
    /// space), same rows. Needs ≥ 4 finite, non-coplanar points; throws Error otherwise.
    RetargetWarp(const Positions& source, const Positions& target);
    /// Warps one point (mm, source space → target space).
    Eigen::Vector3d apply(const Eigen::Vector3d& x) const noexcept;
    /// Warps every row of in (#rows × 3) into out (same shape; must not alias in). No allocation
    /// when out already has the right size.
    void apply(const Positions& in, Positions& out) const noexcept;
    int point_count() const { return static_cast<int>(S_.rows()); }

private:
    Positions S_;                     ///< #points × 3 centres
    Eigen::MatrixX3d W_;              ///< #points × 3 kernel weights
    Eigen::Matrix3d A_;               ///< affine part
    Eigen::Vector3d b_;
};

}  // namespace mofrag::deform
