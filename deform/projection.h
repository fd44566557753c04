#pragma once
// Rest-pose attachment of mesh vertices to the control surface (§5.2 step 3).
#include <Eigen/Core>
#include <vector>

#include "core/marker_layout.h"
#include "core/mesh.h"
#include "deform/bezier_surface.h"

namespace mofrag::deform {

/// Where one mesh vertex sits relative to the control surface.
struct SurfaceAttachment {
    int patch = 0;           ///< sub-patch index
    double u = 0, v = 0;     ///< patch parameters (barycentric (1 − u − v, u, v))
    /// Offset from B(u, v) in the patch frame (e1 = du/|du|, e3 = normal, e2 = e3 × e1), mm.
    /// Inside the surface this is (0, 0, d): the distance along the normal.
    Eigen::Vector3d offset = Eigen::Vector3d::Zero();
    double distance = 0;     ///< |V − B(u, v)| at rest, mm
    double weight = 1;       ///< 1 = follows the surface, 0 = rigid head motion (fall-off outside)
};

/// Options of project_to_surface.
struct ProjectionOptions {
    int samples = 6;                 ///< coarse samples per patch edge
    int candidates = 24;             ///< nearest coarse samples examined per vertex
    int newton_iterations = 25;      ///< Gauss–Newton iterations per candidate
    double orientation_weight = 1.0; ///< distance × (1 + w (1 − cos θ)/2)
    double falloff_start_mm = 5;     ///< tangential distance beyond the boundary where fall-off begins
    double falloff_end_mm = 25;      ///< ... and where the vertex is fully rigid
    /// Optional lip separation: #vertices entries (+1 upper lip, −1 lower lip, 0 either) and
    /// #macro triangles entries (same code); a vertex never attaches to a patch of the other
    /// lip when any other patch exists (when its nearest samples are all on the other lip's
    /// patches, every other patch is tried). Empty = no constraint.
    std::vector<signed char> vertex_side, triangle_side;
    /// With the lip separation: a vertex whose nearest samples are all on the other lip's
    /// patches tries every other patch (false: it keeps the best of the other lip's).
    bool other_lip_fallback = true;
};

/// Which lip each mesh vertex belongs to (+1 upper, −1 lower, 0 neither / undecided): the
/// shorter edge-path distance over the mesh from the vertices nearest the lip_upper and
/// lip_lower markers (rest, #markers × 3 mm), within radius_mm. Paths across the mouth have to go
/// round the corners, so this separates the lips even where they touch.
std::vector<signed char> lip_sides(const Mesh& mesh, const MarkerLayout& layout, const Positions& rest,
                                   double radius_mm = 30);

/// +1 for control triangles with a lip_upper marker, −1 with a lip_lower one, else 0.
std::vector<signed char> triangle_lip_sides(const Eigen::MatrixX3i& triangles, const MarkerLayout& layout);

/// 0 for x ≤ a, 1 for x ≥ b, the cubic 3s² − 2s³ of s = (x − a)/(b − a) between (b > a).
double smoothstep(double a, double b, double x);

/// Projects every vertex (V: #vertices × 3 mm, N: #vertices × 3 unit normals or empty) onto
/// the closest sub-patch: coarse nearest samples (OpenCV flann) then Gauss–Newton on
/// ‖V − B(u, v)‖² clamped to the patch triangle; similar distances are decided by orientation
/// (vertex normal vs patch normal). Outside-surface policy: a vertex whose closest point is on
/// the surface boundary keeps the boundary point's frame and offset (so it follows the
/// nearest boundary frame), with weight falling smoothly (smoothstep) from 1 to 0 between
/// falloff_start_mm and falloff_end_mm of tangential distance beyond the boundary; the rest is
/// blended with the rigid motion of the markers. Runs in parallel (OpenMP).
std::vector<SurfaceAttachment> project_to_surface(const BezierSurface& surface,
                                                  const Eigen::MatrixX3d& V,
                                                  const Eigen::MatrixX3d& N,
                                                  const ProjectionOptions& options = {});

/// Orthonormal frame (e1, e2, e3 as columns) of a patch at (u, v); p receives B(u, v).
Eigen::Matrix3d patch_frame(const ControlNet& b, double u, double v, Eigen::Vector3d* p) noexcept;

}  // namespace mofrag::deform
