// Geometry over core::Mesh on small meshes whose answers are known by construction.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <vector>

#include "geometry/adjacency.h"
#include "geometry/closest_point.h"
#include "geometry/components.h"
#include "geometry/geodesic.h"
#include "geometry/part_names.h"
#include "geometry/unfold.h"

using namespace mofrag::geometry;

namespace {

// A unit square in z = 0 of two triangles (0 1 2, 0 2 3), a separate triangle (4 5 6) at
// z = 10, and vertex 7 that no face uses.
struct Small {
    Eigen::MatrixX3d V;
    Eigen::MatrixX3i F;
};

Small small_mesh() {
    Small m;
    m.V.resize(8, 3);
    m.V << 0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0,  //
        0, 0, 10, 2, 0, 10, 0, 2, 10,         //
        5, 5, 5;
    m.F.resize(3, 3);
    m.F << 0, 1, 2, 0, 2, 3, 4, 5, 6;
    return m;
}

// A strip of n unit squares along x (vertices (i, 0) = 2i, (i, 1) = 2i + 1), each split by
// the diagonal from (i, 0) to (i + 1, 1).
Small strip(int n) {
    Small m;
    m.V.resize(2 * (n + 1), 3);
    for (int i = 0; i <= n; ++i) {
        m.V.row(2 * i) << i, 0, 0;
        m.V.row(2 * i + 1) << i, 1, 0;
    }
    m.F.resize(2 * n, 3);
    for (int i = 0; i < n; ++i) {
        m.F.row(2 * i) << 2 * i, 2 * i + 2, 2 * i + 3;
        m.F.row(2 * i + 1) << 2 * i, 2 * i + 3, 2 * i + 1;
    }
    return m;
}

std::vector<int> items_of(const VertexLists& l, int v) {
    return {l.items.begin() + l.begin(v), l.items.begin() + l.end(v)};
}

}  // namespace

TEST(GeometryAdjacency, NeighboursAndFacesOfEachVertex) {
    const Small m = small_mesh();
    const VertexLists a = vertex_adjacency(8, m.F);
    ASSERT_EQ(a.start.size(), 9u);
    EXPECT_EQ(items_of(a, 0), (std::vector<int>{1, 2, 3}));  // the diagonal's end too
    EXPECT_EQ(items_of(a, 1), (std::vector<int>{0, 2}));
    EXPECT_EQ(items_of(a, 2), (std::vector<int>{0, 1, 3}));
    EXPECT_EQ(items_of(a, 3), (std::vector<int>{0, 2}));
    EXPECT_EQ(items_of(a, 5), (std::vector<int>{4, 6}));
    EXPECT_EQ(a.count(7), 0);
    const VertexLists f = vertex_faces(8, m.F);
    EXPECT_EQ(items_of(f, 0), (std::vector<int>{0, 1}));
    EXPECT_EQ(items_of(f, 1), (std::vector<int>{0}));
    EXPECT_EQ(items_of(f, 3), (std::vector<int>{1}));
    EXPECT_EQ(items_of(f, 6), (std::vector<int>{2}));
    EXPECT_EQ(f.count(7), 0);
}

TEST(GeometryAdjacency, FacesOutsideTheVerticesAreSkipped) {
    Eigen::MatrixX3i F(2, 3);
    F << 0, 1, 2, 0, 2, 9;
    const VertexLists a = vertex_adjacency(3, F);
    EXPECT_EQ(items_of(a, 0), (std::vector<int>{1, 2}));
    EXPECT_EQ(items_of(vertex_faces(3, F), 2), (std::vector<int>{0}));
}

TEST(GeometryComponents, VerticesAndFacesByPiece) {
    const Small m = small_mesh();
    int n = 0;
    EXPECT_EQ(vertex_components(8, m.F, &n), (std::vector<int>{0, 0, 0, 0, 1, 1, 1, -1}));
    EXPECT_EQ(n, 2);
    // Face labels by size: the square (2 faces) first, even when listed after the triangle.
    Eigen::MatrixX3i F(3, 3);
    F << 4, 5, 6, 0, 1, 2, 0, 2, 3;
    EXPECT_EQ(face_components(8, F, &n), (std::vector<int>{1, 0, 0}));
    EXPECT_EQ(n, 2);
}

TEST(GeometryComponents, PiecesJoinedThroughOneVertexAreOne) {
    Eigen::MatrixX3i F(2, 3);
    F << 0, 1, 2, 2, 3, 4;  // a bow tie
    int n = 0;
    EXPECT_EQ(vertex_components(5, F, &n), (std::vector<int>{0, 0, 0, 0, 0}));
    EXPECT_EQ(n, 1);
}

TEST(GeometryClosestPoint, OnATriangleInsideOnAnEdgeAndAtACorner) {
    const Eigen::Vector3d a(0, 0, 0), b(2, 0, 0), c(0, 2, 0);
    EXPECT_TRUE(closest_on_triangle({0.5, 0.5, 3}, a, b, c).isApprox(Eigen::Vector3d(0.5, 0.5, 0)));
    EXPECT_TRUE(closest_on_triangle({1, -4, 1}, a, b, c).isApprox(Eigen::Vector3d(1, 0, 0)));
    EXPECT_TRUE(closest_on_triangle({2, 2, 0}, a, b, c).isApprox(Eigen::Vector3d(1, 1, 0)));  // hypotenuse
    EXPECT_TRUE(closest_on_triangle({5, -1, 0}, a, b, c).isApprox(b));
    EXPECT_TRUE(closest_on_triangle({-1, -1, -1}, a, b, c).isApprox(a));
    EXPECT_TRUE(closest_on_triangle({3, 3, 3}, a, a, a).isApprox(a));  // degenerate
}

TEST(GeometryClosestPoint, SurfaceIndexOverSomeFaces) {
    const Small m = small_mesh();
    const SurfaceIndex all(m.V, m.F);
    SurfaceIndex::Hit h = all.closest({0.75, 0.25, 2});
    EXPECT_EQ(h.face, 0);
    EXPECT_TRUE(h.point.isApprox(Eigen::Vector3d(0.75, 0.25, 0)));
    EXPECT_NEAR(h.distance, 2, 1e-12);
    EXPECT_EQ(h.vertex, 1);
    h = all.closest({0.1, 0.1, 9});
    EXPECT_EQ(h.face, 2);
    EXPECT_NEAR(h.distance, 1, 1e-12);
    const SurfaceIndex square(m.V, m.F, {0, 1});  // the triangle left out
    h = square.closest({0.1, 0.1, 9});
    EXPECT_LT(h.face, 2);
    EXPECT_NEAR(h.distance, 9, 1e-12);
    EXPECT_EQ(square.vertices(), (std::vector<int>{0, 1, 2, 3}));
}

TEST(GeometryGeodesic, DistancesAlongEdges) {
    const Small s = strip(3);
    const std::vector<double> d = geodesic_distances(s.V, s.F, {0});
    ASSERT_EQ(d.size(), 8u);
    EXPECT_DOUBLE_EQ(d[0], 0);
    EXPECT_DOUBLE_EQ(d[2], 1);
    EXPECT_DOUBLE_EQ(d[1], 1);
    EXPECT_DOUBLE_EQ(d[3], std::sqrt(2.0));  // the diagonal
    EXPECT_DOUBLE_EQ(d[6], 3);
    EXPECT_DOUBLE_EQ(d[7], 2 + std::sqrt(2.0));
    // Two sources: each vertex from the nearer.
    const std::vector<double> two = geodesic_distances(s.V, s.F, {0, 6});
    EXPECT_DOUBLE_EQ(two[4], 1);
    EXPECT_DOUBLE_EQ(two[2], 1);
}

TEST(GeometryGeodesic, OnlyAllowedVerticesAreWalked) {
    const Small s = strip(3);
    std::vector<char> allowed(8, 1);
    allowed[2] = allowed[3] = 0;  // the line x = 1 cut: nothing beyond it is reached
    const std::vector<double> d = geodesic_distances(s.V, s.F, {0}, allowed);
    EXPECT_DOUBLE_EQ(d[1], 1);
    EXPECT_TRUE(std::isinf(d[2]));
    EXPECT_TRUE(std::isinf(d[4]));
    allowed.assign(8, 1);
    allowed[2] = 0;  // (1, 0) blocked: round it by the top, 0 → 3 → 5 → 4
    const std::vector<double> around = geodesic_distances(s.V, s.F, {0}, allowed);
    EXPECT_DOUBLE_EQ(around[3], std::sqrt(2.0));
    EXPECT_DOUBLE_EQ(around[4], std::sqrt(2.0) + 2);
}

TEST(GeometryPartNames, WhatANameSays) {
    for (const char* n : {"M_Teeth", "M_GumsTongue", "M_ScleraLeft", "M_IrisRight", "M_EyeLashes", "M_LacrimalFluid",
                          "cornea", "Eyeball_L", "lower_tooth", "TONGUE"})
        EXPECT_TRUE(classify_part(n).non_skin()) << n;
    for (const char* n : {"M_Face", "M_BackHead", "skin", "eyelid_upper", "EyeBrows", "eye_socket", "default"})
        EXPECT_FALSE(classify_part(n).non_skin()) << n;
    EXPECT_TRUE(classify_part("lower_tooth").teeth);
    EXPECT_TRUE(classify_part("lower_tooth").lower);
    EXPECT_TRUE(classify_part("Mandible_gums").lower);
    EXPECT_TRUE(classify_part("upper_gum").upper);
    EXPECT_TRUE(classify_part("M_Maxilla").upper);
    EXPECT_TRUE(classify_part("M_GumsTongue").oral());
    EXPECT_FALSE(classify_part("M_Face").oral());
    EXPECT_TRUE(classify_part("MouthSocket").mouth);
    EXPECT_TRUE(classify_part("M_EyeLashes").lash);
    EXPECT_TRUE(classify_part("M_LacrimalFluid").hidden_eye());
    EXPECT_TRUE(classify_part("M_EyeOcclusion").hidden_eye());
    EXPECT_TRUE(classify_part("EyeBlend_L").hidden_eye());
    EXPECT_FALSE(classify_part("M_IrisLeft").hidden_eye());
    EXPECT_TRUE(classify_part("M_IrisLeft").iris);
}

namespace {

// A 3 × 3 grid of unit squares' corners in z = 0 (vertex 3j + i at (i, j)), each square split
// by its diagonal from (i, j) to (i + 1, j + 1), counter-clockwise seen from +z.
Small grid() {
    Small m;
    m.V.resize(9, 3);
    for (int j = 0; j < 3; ++j)
        for (int i = 0; i < 3; ++i) m.V.row(3 * j + i) << i, j, 0;
    m.F.resize(8, 3);
    int t = 0;
    for (int j = 0; j < 2; ++j)
        for (int i = 0; i < 2; ++i) {
            const int a = 3 * j + i;
            m.F.row(t++) << a, a + 1, a + 4;
            m.F.row(t++) << a, a + 4, a + 3;
        }
    return m;
}

}  // namespace

TEST(GeometryUnfold, AFoldIsRelaxedBackAndTheRimHeld) {
    const Small m = grid();
    std::vector<char> movable(9, 0);
    movable[4] = 1;  // only the middle may move
    Unfolder u(m.V, m.F, movable);
    Eigen::MatrixX3d V = m.V;
    V.row(4) << 2.5, 1, 0;  // dragged past the right edge: the triangles on its right turn over
    u.unfold(V, Eigen::Matrix3d::Identity());
    EXPECT_GT(u.folded_before(), 0);
    EXPECT_EQ(u.folded_after(), 0);
    // The rim is held; the middle goes back towards the mean of its neighbours' displacement
    // (0): over-relaxed steps (factor −0.7 each) until nothing is turned, checked every 10.
    for (int v = 0; v < 9; ++v) {
        if (v == 4) continue;
        EXPECT_EQ(V.row(v), m.V.row(v)) << v;
    }
    EXPECT_LT((V.row(4) - m.V.row(4)).norm(), 0.05 * 1.5);  // 0.7^10 of the 1.5 mm drag
}

TEST(GeometryUnfold, NothingTurnedNothingMoves) {
    const Small m = grid();
    Unfolder u(m.V, m.F, std::vector<char>(9, 1));
    Eigen::MatrixX3d V = m.V;
    V.row(4) << 1.3, 1.2, 0.4;  // moved, but no triangle turned over
    const Eigen::MatrixX3d before = V;
    u.unfold(V, Eigen::Matrix3d::Identity());
    EXPECT_EQ(u.folded_before(), 0);
    EXPECT_EQ(V, before);
    // The same mesh turned about x by 180° (its normals flipped) is judged against rest normals
    // turned with it: a check that ignored the rotation would find every triangle turned over.
    const Eigen::Matrix3d half_turn = Eigen::Vector3d(1, -1, -1).asDiagonal();
    Eigen::MatrixX3d turned = (half_turn * V.transpose()).transpose();
    u.unfold(turned, half_turn);
    EXPECT_EQ(u.folded_before(), 0);
}
