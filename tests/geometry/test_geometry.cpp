// Geometry over core::Mesh on small meshes whose answers are known by construction.
#include <gtest/gtest.h>

#include <vector>

#include "geometry/components.h"
#include "geometry/part_names.h"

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

}  // namespace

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
