// The retargeting warp where takes really are: world coordinates (~1 m from the origin, Z-up,
// mm). Ground truth is the warp's own symmetry: f(x) = Σ wᵢ |x − sᵢ|³ + A x + b with
// Σ wᵢ = 0, Σ wᵢ sᵢᵀ = 0 is unique, and for rigid motions G of the source space and H of the
// target space, H ∘ f ∘ G⁻¹ is of the same form and interpolates (G sᵢ, H tᵢ); so the warp of the
// moved problem is exactly f_{Gs,Ht}(G x) = H f_{s,t}(x).
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <functional>
#include <string>

#include "core/error.h"
#include "deform/retarget.h"
#include "tests/deform/synthetic_face.h"

using namespace mofrag;
using namespace mofrag::deform;

namespace {

std::string error_of(const std::function<void()>& f) {
    try {
        f();
    } catch (const Error& e) {
        return e.what();
    }
    return "";
}

Positions moved(const Eigen::Isometry3d& G, const Positions& P) {
    return ((P * G.linear().transpose()).rowwise() + G.translation().transpose()).eval();
}

// A capture volume pose: the face (looking along +z at the origin) turned to look along −y with
// +z up, turned 35° about the vertical, and 1200, −800, 1500 mm from the origin.
Eigen::Isometry3d world_pose() {
    Eigen::Isometry3d G = Eigen::Isometry3d::Identity();
    G.linear() = (Eigen::AngleAxisd(0.61, Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitX()))
                     .toRotationMatrix();
    G.translation() = Eigen::Vector3d(1200, -800, 1500);
    return G;
}

// The actor's rest markers (source) and the target mesh's labelled points: another face, a
// little larger and not a similarity of the actor's.
struct Problem {
    Positions source, target, queries;
};
Problem origin_problem() {
    const auto f = test::synthetic_face();
    Problem p;
    p.source = f.rest;
    p.target = 1.08 * f.rest;
    for (Eigen::Index i = 0; i < p.target.rows(); ++i)
        p.target.row(i) += test::smooth_motion(1.5 * f.rest.row(i).transpose()).transpose();
    // Mesh vertices between and beyond the markers, and the markers themselves.
    p.queries.resize(f.mesh.V.rows() / 37 + 1, 3);
    for (Eigen::Index k = 0; k < p.queries.rows(); ++k) p.queries.row(k) = f.mesh.V.row(37 * k);
    return p;
}

double max_distance(const Positions& a, const Positions& b) { return (a - b).rowwise().norm().maxCoeff(); }

TEST(RetargetWorld, MovingBothSetsTogetherMovesTheWarpedPoints) {
    const Problem p = origin_problem();
    const Eigen::Isometry3d G = world_pose();
    const RetargetWarp at_origin(p.source, p.target);
    const RetargetWarp in_world(moved(G, p.source), moved(G, p.target));  // threw "coplanar or repeated"
    Positions a, b;
    at_origin.apply(p.queries, a);
    in_world.apply(moved(G, p.queries), b);
    EXPECT_LT(max_distance(b, moved(G, a)), 1e-6);  // mm
    // ...and it still interpolates its points.
    in_world.apply(moved(G, p.source), b);
    EXPECT_LT(max_distance(b, moved(G, p.target)), 1e-6);
}

TEST(RetargetWorld, SourceInWorldTargetAtTheMeshGivesTheSameWarp) {
    // The usual case: the take in capture-volume coordinates, the target mesh near its origin.
    const Problem p = origin_problem();
    const Eigen::Isometry3d G = world_pose();
    const RetargetWarp at_origin(p.source, p.target);
    const RetargetWarp from_world(moved(G, p.source), p.target);
    Positions a, b;
    at_origin.apply(p.queries, a);
    from_world.apply(moved(G, p.queries), b);
    EXPECT_LT(max_distance(a, b), 1e-6);
    // Target space moved by another rigid motion H: outputs move by H.
    Eigen::Isometry3d H = Eigen::Isometry3d::Identity();
    H.linear() = Eigen::AngleAxisd(-1.1, Eigen::Vector3d(1, 1, 0).normalized()).toRotationMatrix();
    H.translation() = Eigen::Vector3d(-300, 2500, 40);
    const RetargetWarp both(moved(G, p.source), moved(H, p.target));
    both.apply(moved(G, p.queries), b);
    EXPECT_LT(max_distance(b, moved(H, a)), 1e-6);
}

TEST(RetargetWorld, CoplanarSourcePointsAreNamedWithTheirThickness) {
    // Markers on a flat card: no affine part in the normal direction.
    Positions flat(9, 3);
    for (int k = 0; k < 9; ++k) flat.row(k) = Eigen::RowVector3d(-40 + 10 * k, 25 * std::sin(k), 0);
    const Eigen::Isometry3d G = world_pose();
    const std::string e = error_of([&] { RetargetWarp(moved(G, flat), flat); });
    EXPECT_NE(e.find("coplanar"), std::string::npos) << e;
    EXPECT_NE(e.find("mm from one plane"), std::string::npos) << e;
    EXPECT_EQ(e.find("repeated"), std::string::npos) << e;
}

TEST(RetargetWorld, RepeatedAndTooFewPointsSayWhich) {
    const Problem p = origin_problem();
    const Eigen::Isometry3d G = world_pose();
    Positions src = moved(G, p.source);
    src.row(7) = src.row(3);
    std::string e = error_of([&] { RetargetWarp(src, p.target); });
    EXPECT_NE(e.find("source points 3 and 7 are at the same place"), std::string::npos) << e;
    e = error_of([&] { RetargetWarp(Positions(p.source.topRows(3)), Positions(p.target.topRows(3))); });
    EXPECT_NE(e.find("at least 4"), std::string::npos) << e;
    EXPECT_NE(e.find("got 3"), std::string::npos) << e;
    e = error_of([&] { RetargetWarp(p.source, Positions(p.target.topRows(10))); });
    EXPECT_NE(e.find("but 10 target points"), std::string::npos) << e;
    Positions nan = p.target;
    nan(5, 2) = std::nan("");
    e = error_of([&] { RetargetWarp(p.source, nan); });
    EXPECT_NE(e.find("target point 5 is not finite"), std::string::npos) << e;
    // Collinear points are not called coplanar.
    Positions line(6, 3);
    for (int k = 0; k < 6; ++k) line.row(k) = Eigen::RowVector3d(1000 + 7.0 * k, -800 + 3.0 * k, 1500 - 2.0 * k);
    e = error_of([&] { RetargetWarp(line, line); });
    EXPECT_NE(e.find("collinear"), std::string::npos) << e;
}

}  // namespace
