#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>

#include "core/error.h"
#include "sim/face_rig.h"
#include "sim/detail/procedural.h"

using namespace mofrag;
using namespace mofrag::sim;

namespace {
const FaceRig& rig() {
    static const FaceRig r = procedural_rig();
    return r;
}
Eigen::Vector3d marker(const Positions& P, const std::string& name) {
    return P.row(*rig().layout.index_of(name)).transpose();
}
}  // namespace

TEST(ProceduralRig, SizeLayoutAndShapes) {
    const FaceRig& r = rig();
    EXPECT_GT(r.neutral.vertex_count(), 15000);
    EXPECT_LT(r.neutral.vertex_count(), 25000);
    EXPECT_EQ(mesh_problem(r.neutral), "");
    ASSERT_EQ(r.layout.size(), 73);
    EXPECT_EQ(r.layout.indices_in(MarkerGroup::Jig).size(), 7u);
    EXPECT_EQ(r.jig_rest.rows(), 7);
    for (const auto& m : r.layout.markers()) {
        if (m.group == MarkerGroup::Jig) EXPECT_FALSE(m.vertex) << m.name;
        else ASSERT_TRUE(m.vertex) << m.name;
    }
    EXPECT_GE(r.layout.indices_in(MarkerGroup::LipUpper).size(), 8u);
    EXPECT_GE(r.layout.indices_in(MarkerGroup::LipLower).size(), 8u);
    for (auto g : {MarkerGroup::Forehead, MarkerGroup::Brow, MarkerGroup::Nose, MarkerGroup::Cheek,
                   MarkerGroup::Chin, MarkerGroup::Jaw})
        EXPECT_GE(r.layout.indices_in(g).size(), 3u) << group_name(g);
    for (const char* n : {"jawOpen", "mouthClose", "mouthFunnel", "mouthPucker", "mouthSmile_L", "mouthSmile_R",
                          "mouthStretch_L", "mouthStretch_R", "mouthRollLower", "mouthRollUpper", "mouthShrugLower",
                          "mouthShrugUpper", "mouthPress_L", "mouthPress_R", "mouthLowerDown_L", "mouthLowerDown_R",
                          "mouthUpperUp_L", "mouthUpperUp_R", "browInnerUp", "cheekPuff"}) {
        auto k = r.shape_index(n);
        ASSERT_TRUE(k) << n;
        EXPECT_GT(r.shape_deltas[static_cast<size_t>(*k)].rowwise().norm().maxCoeff(), 2.0) << n;
        EXPECT_EQ(r.shape_deltas[static_cast<size_t>(*k)].rows(), r.neutral.vertex_count()) << n;
    }
}

TEST(ProceduralRig, IsDeterministic) {
    FaceRig again = procedural_rig();
    EXPECT_EQ(again.neutral.V, rig().neutral.V);
    EXPECT_EQ(again.neutral.F, rig().neutral.F);
    EXPECT_EQ(again.layout.names(), rig().layout.names());
}

TEST(ProceduralRig, FaceProportions) {
    // Head-sized, facing +Z: the nose tip is the front-most point of the face, the chin is
    // below the mouth, the eyes above the nose, and the mouth about 50 mm wide.
    Positions P = marker_positions(rig(), ArkitWeights{});
    const Eigen::MatrixX3d& V = rig().neutral.V;
    const double height = V.col(1).maxCoeff() - V.col(1).minCoeff();
    EXPECT_GT(height, 200);
    EXPECT_LT(height, 400);
    Eigen::Vector3d tip = marker(P, "NT"), chin = marker(P, "CH2"), ul = marker(P, "UL1"), fh = marker(P, "FH1");
    EXPECT_GT(tip.z(), ul.z() + 8);
    EXPECT_GT(tip.z(), fh.z() + 15);
    EXPECT_LT(chin.y(), ul.y() - 30);
    EXPECT_GT(fh.y(), tip.y() + 60);
    const double mouth = (marker(P, "UL4L") - marker(P, "UL4R")).norm();
    EXPECT_GT(mouth, 40);
    EXPECT_LT(mouth, 60);
}

TEST(ProceduralRig, MarkersAreAboutEightMillimetresApart) {
    Positions P = marker_positions(rig(), ArkitWeights{});
    double closest = 1e9;
    std::string pair;
    for (int i = 0; i < P.rows(); ++i)
        for (int j = i + 1; j < P.rows(); ++j) {
            double d = (P.row(i) - P.row(j)).norm();
            if (d < closest) closest = d, pair = rig().layout[i].name + "-" + rig().layout[j].name;
        }
    EXPECT_GE(closest, 7.0) << pair;
}

TEST(ProceduralRig, MouthIsASlitThatOpensWithTheJaw) {
    ProceduralHead head = procedural_head();
    ASSERT_GT(head.seam_upper.size(), 8u);
    ASSERT_EQ(head.seam_upper.size(), head.seam_lower.size());
    const FaceRig& r = rig();
    const Eigen::MatrixX3d open = posed_vertices(r, ArkitWeights{{"jawOpen", 1.0}});
    const Eigen::MatrixX3d closed = posed_vertices(r, ArkitWeights{{"jawOpen", 1.0}, {"mouthClose", 1.0}});
    double max_gap = 0, max_closed_gap = 0;
    for (size_t k = 0; k < head.seam_upper.size(); ++k) {
        const int u = head.seam_upper[k], l = head.seam_lower[k];
        EXPECT_EQ(r.neutral.V.row(u), r.neutral.V.row(l));  // two sheets meeting at rest
        max_gap = std::max(max_gap, (open.row(u) - open.row(l)).norm());
        max_closed_gap = std::max(max_closed_gap, (closed.row(u) - closed.row(l)).norm());
        if (std::abs(r.neutral.V(u, 0)) < 15) {
            EXPECT_LT((open.row(u) - r.neutral.V.row(u)).norm(), 1.0);  // the upper lip stays
        }
    }
    EXPECT_GT(max_gap, 20.0);
    EXPECT_LT(max_closed_gap, 1e-9);
}

TEST(ProceduralRig, JawOpenMovesTheChinRigidly) {
    // Away from the lips the jaw shape is a rotation: distances among chin and jaw markers
    // are kept, and every one of them turns about one common axis (the hinge), so the
    // displacement is perpendicular to x.
    const FaceRig& r = rig();
    Positions P0 = marker_positions(r, ArkitWeights{});
    Positions P1 = marker_positions(r, ArkitWeights{{"jawOpen", 1.0}});
    const std::vector<std::string> names = {"CH1", "CH2", "CH3L", "CH3R", "LL0"};
    for (size_t i = 0; i < names.size(); ++i) {
        Eigen::Vector3d d = marker(P1, names[i]) - marker(P0, names[i]);
        EXPECT_GT(d.norm(), 15.0) << names[i];
        EXPECT_LT(std::abs(d.x()), 1e-9) << names[i];
        EXPECT_LT(d.y(), 0) << names[i];
        for (size_t j = i + 1; j < names.size(); ++j) {
            double a = (marker(P0, names[i]) - marker(P0, names[j])).norm();
            double b = (marker(P1, names[i]) - marker(P1, names[j])).norm();
            EXPECT_NEAR(a, b, 1e-9) << names[i] << "-" << names[j];
        }
    }
    // The forehead and nose do not move with the jaw.
    for (const char* n : {"FH1", "NT", "BR1L"}) EXPECT_LT((marker(P1, n) - marker(P0, n)).norm(), 1e-9) << n;
}

TEST(ProceduralRig, LeftAndRightShapesMirror) {
    const FaceRig& r = rig();
    Positions P0 = marker_positions(r, ArkitWeights{});
    Positions L = marker_positions(r, ArkitWeights{{"mouthSmile_L", 1.0}});
    Positions R = marker_positions(r, ArkitWeights{{"mouthSmile_R", 1.0}});
    Eigen::Vector3d dl = marker(L, "UL4L") - marker(P0, "UL4L");
    Eigen::Vector3d dr = marker(R, "UL4R") - marker(P0, "UL4R");
    EXPECT_GT(dl.y(), 2.0);  // the corner goes up and out, to the subject's left (+x)
    EXPECT_GT(dl.x(), 1.0);
    EXPECT_NEAR(dl.x(), -dr.x(), 0.5);
    EXPECT_NEAR(dl.y(), dr.y(), 0.5);
    EXPECT_LT((marker(L, "UL4R") - marker(P0, "UL4R")).norm(), 0.5 * dl.norm());
}

TEST(ProceduralRig, MarkerPositionsFollowTheMesh) {
    const FaceRig& r = rig();
    ArkitWeights w{{"jawOpen", 0.4}, {"mouthPucker", 0.7}, {"browInnerUp", 0.3}};
    Eigen::MatrixX3d V = posed_vertices(r, w);
    Positions P = marker_positions(r, w);
    int jig = 0;
    for (int i = 0; i < r.layout.size(); ++i) {
        if (r.layout[i].vertex) EXPECT_LT((P.row(i) - V.row(*r.layout[i].vertex)).norm(), 1e-12);
        else EXPECT_EQ(P.row(i), r.jig_rest.row(jig++));
    }
    EXPECT_EQ(posed_vertices(r, ArkitWeights{}), r.neutral.V);
}

TEST(ProceduralRig, UnknownShapeNameIsAClearError) {
    try {
        posed_vertices(rig(), ArkitWeights{{"jawOpen", 0.2}, {"mouthSmileLeft", 1.0}});
        FAIL() << "no error";
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("mouthSmileLeft"), std::string::npos) << e.what();
    }
}
