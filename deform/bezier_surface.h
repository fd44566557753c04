#pragma once
// The BIDs control surface (§5.2 step 2): every control triangle split Clough–Tocher into
// three cubic Bézier triangles, interpolating the markers, G1 across every edge.
#include <Eigen/Core>
#include <array>
#include <vector>

#include "core/marker_frame.h"
#include "deform/triangulation.h"

namespace mofrag::deform {

/// Control net of one cubic Bézier triangle: 10 × 3 points (mm), rows
/// b300,b210,b201,b120,b111,b102,b030,b021,b012,b003 (exponents of corners c0, c1, c2).
using ControlNet = Eigen::Matrix<double, 10, 3>;

/// Row of b_ijk (i + j + k = 3) in a ControlNet.
constexpr int net_index(int i, int j) { return (3 - i) * (4 - i) / 2 + (3 - i - j); }

/// Point and first derivatives of a cubic Bézier triangle at patch parameters (u, v), with
/// barycentric coordinates (1 − u − v, u, v) of (c0, c1, c2). Any output may be null.
void evaluate_patch(const ControlNet& b, double u, double v, Eigen::Vector3d* p,
                    Eigen::Vector3d* du, Eigen::Vector3d* dv) noexcept;

/// Unit normal du × dv / |du × dv| of a patch at (u, v) (zero if degenerate).
Eigen::Vector3d patch_normal(const ControlNet& b, double u, double v) noexcept;

/// The G1 Clough–Tocher control surface over a control triangulation.
///
/// Construction (documented choice): the markers' 2D face parameterisation is one planar
/// domain shared by all triangles, and each coordinate x, y, z is a C1 Clough–Tocher cubic
/// interpolant over that domain (Farin 1986, "Triangular Bernstein–Bézier patches", §
/// split-domain CT; Mann's survey, the C1 CT scheme). A C1 map from a planar domain with
/// rank-2 Jacobian has continuous tangent planes, so the surface is G1 across every macro
/// and micro edge exactly, not approximately. The per-vertex Jacobian (3 × 2, the tangent
/// plane) is a weighted least-squares fit (quadratic when ≥ 5 neighbours, else linear) to
/// the marker's 1-ring; the cross-boundary derivative along each macro edge is made linear
/// (the classical CT condition), so it depends only on that edge's two markers and shared
/// neighbour Jacobians. Locality: a marker moves its own Jacobian and its 1-ring's, hence
/// only triangles with a corner in its 1-ring; triangles two rings away are bit-identical.
/// Local split-domain G1 schemes for arbitrary 3D tangent planes (Shirman–Séquin, Piper)
/// need quartic sub-patches; the common domain keeps them cubic.
class BezierSurface {
public:
    /// Builds the surface at rest. rest: #markers × 3 mm; t.domain: #markers × 2.
    BezierSurface(const ControlTriangulation& t, const Positions& rest);

    /// Rebuilds every control net from marker positions (#markers × 3 mm). No allocation.
    void update(const Positions& markers) noexcept;

    int macro_count() const { return static_cast<int>(T_.rows()); }
    int patch_count() const { return 3 * macro_count(); }
    /// Control net of sub-patch p = 3 × macro + s (s = 0..2, corners: macro corner s, s + 1, centre).
    const ControlNet& net(int p) const { return nets_[static_cast<size_t>(p)]; }
    /// Marker rows of patch p's macro triangle corners.
    Eigen::Vector3i macro_markers(int p) const { return T_.row(p / 3).transpose(); }
    /// Patches whose macro triangle is adjacent across patch p's outer edge c0c1 (or −1).
    int neighbour_macro(int macro, int edge) const { return adj_(macro, edge); }
    /// True if patch p's outer edge (c0, c1) lies on the surface boundary.
    bool outer_edge_on_boundary(int p) const { return adj_(p / 3, (p % 3 + 2) % 3) < 0; }
    const ControlTriangulation& triangulation() const { return tri_; }
    /// Estimated tangent-plane Jacobian d(position)/d(domain) at marker m (3 × 2), from the last update.
    const Eigen::Matrix<double, 3, 2>& jacobian(int m) const { return J_[static_cast<size_t>(m)]; }
    /// Markers used by the triangulation (rows with at least one triangle).
    const std::vector<int>& used_markers() const { return used_; }
    /// Median 3D length of the control edges at rest (mm).
    double median_edge_length() const { return median_edge_; }

private:
    struct Gradient {
        std::vector<int> neighbours;
        std::vector<Eigen::Vector2d> weights;  ///< d/du, d/dv weights of (P_n − P_m)
    };
    ControlTriangulation tri_;
    Eigen::MatrixX3i T_;
    Eigen::MatrixX3i adj_;
    std::vector<int> used_;
    std::vector<Gradient> gradients_;
    std::vector<Eigen::Matrix<double, 3, 2>> J_;
    std::vector<ControlNet> nets_;
    double median_edge_ = 0;
    void build_macro(int t, const Positions& P) noexcept;
};

}  // namespace mofrag::deform
