#pragma once
// The one weighted rigid alignment (Kabsch with weights and a reflection fix) used everywhere a
// pose is fitted to corresponding points: head stabilisation, the deformers' rigid part,
// corpus alignment, the viewer's face driver.
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <optional>

namespace mofrag {

/// Rigid transform T (rotation with det +1, translation; no scale) minimising
/// Σ wᵢ |T fromᵢ − toᵢ|². from, to: #points × 3, same row order, mm (any one space each).
/// weights: #points, ≥ 0; empty = all ones. A point is used when its weight is finite and > 0
/// and both of its rows are finite. std::nullopt when fewer than 3 points are used, the sizes
/// differ, or the used points are degenerate (all repeated or collinear: the rotation about
/// their line is undetermined).
std::optional<Eigen::Isometry3d> rigid_alignment(const Eigen::MatrixX3d& from, const Eigen::MatrixX3d& to,
                                                 const Eigen::VectorXd& weights = {});

/// The same for points as columns: from, to: 3 × #points (a row-major #points × 3 matrix's
/// transpose binds without a copy); weights: from.cols() values, or nullptr = all ones.
/// Never allocates, never throws: for per-frame code.
std::optional<Eigen::Isometry3d> rigid_alignment(const Eigen::Ref<const Eigen::Matrix3Xd>& from,
                                                 const Eigen::Ref<const Eigen::Matrix3Xd>& to,
                                                 const double* weights) noexcept;

}  // namespace mofrag
