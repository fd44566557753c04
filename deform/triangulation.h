#pragma once
// Control triangulation of the markers at rest (§5.2 step 1).
#include <Eigen/Core>
#include <optional>
#include <string>
#include <vector>

#include "core/marker_frame.h"
#include "core/marker_layout.h"

namespace mofrag::deform {

/// Markers triangulated over a 2D parameter domain.
struct ControlTriangulation {
    Eigen::MatrixX3i triangles;  ///< #triangles × 3 marker rows, counter-clockwise in `domain`
    Eigen::MatrixX2d domain;     ///< #markers × 2 parameter coordinates (mm, face plane)
};

/// Options of control_triangulation.
struct TriangulationOptions {
    /// Delaunay only: peel boundary triangles with a domain angle below this (degrees).
    double sliver_angle_deg = 12.0;
    /// Delaunay only: also peel boundary triangles whose longest 3D edge exceeds this many
    /// median edge lengths (long hull edges over concavities); 0 disables.
    double long_edge_factor = 3.0;
    /// False and the reason for a bad value.
    bool valid(std::string* why) const;
};

/// 2D face parameterisation of rest markers (#markers × 3 mm): orthographic projection to the
/// PCA plane (largest two axes), oriented so that the plane normal a × b points along
/// `outward` when given. Returns #markers × 2 mm. Throws Error when the markers are
/// non-finite, fewer than 3 or collinear.
Eigen::MatrixX2d face_parameterization(const Positions& rest,
                                       const std::optional<Eigen::Vector3d>& outward = std::nullopt);

/// The control triangulation: layout.triangles when present (checked, re-oriented), else
/// Delaunay (OpenCV Subdiv2D) of the parameterised markers with boundary slivers peeled.
/// Never a triangle holding both a lip_upper and a lip_lower marker (Delaunay: removed;
/// layout: rejected). Throws Error naming the markers for an invalid triangulation.
ControlTriangulation control_triangulation(const MarkerLayout& layout, const Positions& rest,
                                           const TriangulationOptions& options = {},
                                           const std::optional<Eigen::Vector3d>& outward = std::nullopt);

/// Empty if `t` is valid for `layout` (indices in range, no repeated corner, no edge in > 2
/// triangles, no degenerate or folded triangle, none across the mouth), else the reason,
/// naming the markers.
std::string triangulation_problem(const ControlTriangulation& t, const MarkerLayout& layout,
                                  const Positions& rest);

/// 1-ring of every marker in triangles (#markers lists, sorted, no duplicates).
std::vector<std::vector<int>> marker_neighbours(const Eigen::MatrixX3i& triangles, int marker_count);

/// Triangles adjacent across each edge: #triangles × 3, entry e = neighbour across the edge
/// opposite corner e (corners (e+1, e+2)), −1 on the boundary.
Eigen::MatrixX3i triangle_adjacency(const Eigen::MatrixX3i& triangles);

}  // namespace mofrag::deform
