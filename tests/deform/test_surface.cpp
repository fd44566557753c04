#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstring>
#include <queue>

#include "deform/bezier_surface.h"
#include "deform/triangulation.h"
#include "tests/deform/synthetic_face.h"

using namespace mofrag;
using namespace mofrag::deform;

namespace {

Positions moved_markers(const Positions& rest) {
    Positions P = rest;
    for (Eigen::Index i = 0; i < P.rows(); ++i)
        P.row(i) += test::smooth_motion(rest.row(i).transpose()).transpose();
    // Plus an irregular part so nothing is accidentally polynomial.
    std::mt19937 rng(3);
    std::normal_distribution<double> g(0, 1.5);
    for (Eigen::Index i = 0; i < P.rows(); ++i)
        for (int c = 0; c < 3; ++c) P(i, c) += g(rng);
    return P;
}

double angle(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
    return std::atan2(a.cross(b).norm(), a.dot(b));
}

}  // namespace

TEST(ControlTriangulation, DelaunayIsValidAndNeverCrossesTheMouth) {
    const auto f = test::synthetic_face();
    const auto t = control_triangulation(f.layout, f.rest, {}, Eigen::Vector3d(0, 0, 1));
    ASSERT_GT(t.triangles.rows(), 40);
    EXPECT_EQ(triangulation_problem(t, f.layout, f.rest), "");
    for (Eigen::Index k = 0; k < t.triangles.rows(); ++k) {
        bool up = false, low = false;
        for (int c = 0; c < 3; ++c) {
            up |= f.layout[t.triangles(k, c)].group == MarkerGroup::LipUpper;
            low |= f.layout[t.triangles(k, c)].group == MarkerGroup::LipLower;
        }
        EXPECT_FALSE(up && low) << "triangle " << k << " spans the mouth";
    }
}

TEST(BezierSurface, InterpolatesTheMarkers) {
    const auto f = test::synthetic_face();
    const auto t = control_triangulation(f.layout, f.rest, {}, Eigen::Vector3d(0, 0, 1));
    BezierSurface s(t, f.rest);
    for (const Positions& P : {f.rest, moved_markers(f.rest)}) {
        s.update(P);
        double worst = 0;
        for (int p = 0; p < s.patch_count(); ++p) {
            const Eigen::Vector3i m = s.macro_markers(p);
            const int a = m[p % 3], b = m[(p % 3 + 1) % 3];
            Eigen::Vector3d x0, x1;
            evaluate_patch(s.net(p), 0, 0, &x0, nullptr, nullptr);
            evaluate_patch(s.net(p), 1, 0, &x1, nullptr, nullptr);
            worst = std::max({worst, (x0 - P.row(a).transpose()).norm(), (x1 - P.row(b).transpose()).norm()});
        }
        EXPECT_LT(worst, 1e-9);
    }
}

TEST(BezierSurface, IsG1AcrossEveryMacroAndMicroEdge) {
    const auto f = test::synthetic_face();
    const auto t = control_triangulation(f.layout, f.rest, {}, Eigen::Vector3d(0, 0, 1));
    BezierSurface s(t, f.rest);
    s.update(moved_markers(f.rest));
    const Eigen::MatrixX3i& T = t.triangles;
    double macro_angle = 0, micro_angle = 0, gap = 0;
    int macro_edges = 0, micro_edges = 0;
    for (int m = 0; m < s.macro_count(); ++m) {
        for (int sidx = 0; sidx < 3; ++sidx) {
            const int pa = 3 * m + sidx;
            // Micro edge: corner s → centre, shared with sub-patch s − 1 (where it is c1 → c2).
            const int pb = 3 * m + (sidx + 2) % 3;
            ++micro_edges;
            for (int k = 1; k < 10; ++k) {
                const double v = k / 10.0;
                Eigen::Vector3d xa, xb;
                evaluate_patch(s.net(pa), 0, v, &xa, nullptr, nullptr);
                evaluate_patch(s.net(pb), 1 - v, v, &xb, nullptr, nullptr);
                gap = std::max(gap, (xa - xb).norm());
                micro_angle = std::max(micro_angle, angle(patch_normal(s.net(pa), 0, v), patch_normal(s.net(pb), 1 - v, v)));
            }
            // Macro edge: corners s, s+1, shared with the neighbouring macro triangle reversed.
            const int a = T(m, sidx), b = T(m, (sidx + 1) % 3);
            const int nm = s.neighbour_macro(m, (sidx + 2) % 3);
            if (nm < 0 || nm < m) continue;
            int sb = -1;
            for (int q = 0; q < 3; ++q)
                if (T(nm, q) == b && T(nm, (q + 1) % 3) == a) sb = q;
            ASSERT_GE(sb, 0) << "adjacent triangle does not share the edge with opposite winding";
            ++macro_edges;
            for (int k = 1; k < 10; ++k) {
                const double u = k / 10.0;
                Eigen::Vector3d xa, xb;
                evaluate_patch(s.net(pa), u, 0, &xa, nullptr, nullptr);
                evaluate_patch(s.net(3 * nm + sb), 1 - u, 0, &xb, nullptr, nullptr);
                gap = std::max(gap, (xa - xb).norm());
                macro_angle = std::max(macro_angle,
                                       angle(patch_normal(s.net(pa), u, 0), patch_normal(s.net(3 * nm + sb), 1 - u, 0)));
            }
        }
    }
    ASSERT_GT(macro_edges, 50);
    std::printf("G1: %d interior macro edges max normal angle %.3g rad; %d micro edges max %.3g rad; max gap %.3g mm\n",
                macro_edges, macro_angle, micro_edges, micro_angle, gap);
    RecordProperty("max_macro_edge_angle_rad", std::to_string(macro_angle));
    RecordProperty("max_micro_edge_angle_rad", std::to_string(micro_angle));
    EXPECT_LT(gap, 1e-9);
    EXPECT_LT(macro_angle, 1e-6);
    EXPECT_LT(micro_angle, 1e-6);
}

TEST(BezierSurface, MovingOneMarkerLeavesPatchesTwoRingsAwayBitIdentical) {
    const auto f = test::synthetic_face();
    const auto t = control_triangulation(f.layout, f.rest, {}, Eigen::Vector3d(0, 0, 1));
    BezierSurface s(t, f.rest);
    const Positions base = moved_markers(f.rest);
    s.update(base);
    std::vector<ControlNet> before;
    for (int p = 0; p < s.patch_count(); ++p) before.push_back(s.net(p));
    const int n = static_cast<int>(f.rest.rows());
    const auto nb = marker_neighbours(t.triangles, n);
    // An interior marker: the one nearest the middle of the cheek.
    int moved = 0;
    double best = INFINITY;
    for (int i = 0; i < n; ++i) {
        const double d = (f.rest.row(i) - Eigen::RowVector3d(30, 10, 0)).head<2>().norm();
        if (d < best) { best = d; moved = i; }
    }
    std::vector<int> dist(static_cast<size_t>(n), 1 << 20);
    std::queue<int> q;
    dist[static_cast<size_t>(moved)] = 0;
    q.push(moved);
    while (!q.empty()) {
        const int a = q.front();
        q.pop();
        for (int b : nb[static_cast<size_t>(a)])
            if (dist[static_cast<size_t>(b)] > dist[static_cast<size_t>(a)] + 1) {
                dist[static_cast<size_t>(b)] = dist[static_cast<size_t>(a)] + 1;
                q.push(b);
            }
    }
    Positions P = base;
    P.row(moved) += Eigen::RowVector3d(3, -2, 5);
    s.update(P);
    int far = 0, near_changed = 0;
    for (int p = 0; p < s.patch_count(); ++p) {
        const Eigen::Vector3i m = s.macro_markers(p);
        const int d = std::min({dist[static_cast<size_t>(m[0])], dist[static_cast<size_t>(m[1])], dist[static_cast<size_t>(m[2])]});
        const bool same = std::memcmp(before[static_cast<size_t>(p)].data(), s.net(p).data(), sizeof(ControlNet)) == 0;
        if (d >= 2) {
            ++far;
            EXPECT_TRUE(same) << "patch " << p << " two rings away changed";
        } else if (!same) {
            ++near_changed;
        }
    }
    EXPECT_GT(far, 50);
    EXPECT_GT(near_changed, 6);
}

TEST(BezierSurface, RigidMotionOfMarkersMovesTheSurfaceRigidly) {
    const auto f = test::synthetic_face();
    const auto t = control_triangulation(f.layout, f.rest, {}, Eigen::Vector3d(0, 0, 1));
    BezierSurface s(t, f.rest);
    std::vector<ControlNet> rest_nets;
    for (int p = 0; p < s.patch_count(); ++p) rest_nets.push_back(s.net(p));
    const Eigen::Matrix3d R = Eigen::AngleAxisd(0.4, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
    const Eigen::RowVector3d tr(10, -4, 7);
    Positions P = (f.rest * R.transpose()).rowwise() + tr;
    s.update(P);
    double worst = 0;
    for (int p = 0; p < s.patch_count(); ++p) {
        const ControlNet expect = (rest_nets[static_cast<size_t>(p)] * R.transpose()).rowwise() + tr;
        worst = std::max(worst, (expect - s.net(p)).cwiseAbs().maxCoeff());
    }
    EXPECT_LT(worst, 1e-9);
}
