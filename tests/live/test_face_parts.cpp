// The live face moves non-skin parts rigidly: head parts stay at rest in mesh space, jaw parts
// follow the jaw markers' rigid motion. Ground truth: a generated mesh whose parts and jaw
// motion are known by construction, and the ICT FaceKit's own materials and jawOpen shape.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cstdio>
#include <set>
#include <utility>

#include "deform/face_parts.h"
#include "live/face.h"
#include "live/faces.h"
#include "sim/face_rig.h"
#include "tests/deform/face_parts_mesh.h"
#include "tests/support/test_support.h"

using namespace mofrag;
using deform::RigidPart;

namespace {

/// Largest change (mm) of the distance between any vertex of `part` and eight vertices spread
/// over it: zero for a rigid motion (eight anchors that are not coplanar fix it).
double rigidity_error(const std::vector<int>& part, const Eigen::MatrixX3d& rest, const Eigen::MatrixX3d& moved) {
    double worst = 0;
    const size_t n = part.size();
    for (size_t a = 0; a < 8 && n > 0; ++a) {
        const int i = part[a * (n - 1) / 7];
        for (int j : part) {
            const double d0 = (rest.row(i) - rest.row(j)).norm(), d1 = (moved.row(i) - moved.row(j)).norm();
            worst = std::max(worst, std::abs(d1 - d0));
        }
    }
    return worst;
}

MarkerFrame frame_of(const Positions& P) {
    MarkerFrame f(static_cast<int>(P.rows()));
    for (int i = 0; i < P.rows(); ++i) f.set(i, P.row(i).transpose());
    return f;
}

}  // namespace

TEST(FaceParts, GeneratedPartsStayRigidAndLowerTeethFollowAKnownJawMotion) {
    const test::PartsFace p = test::parts_face(true);
    auto b = std::make_shared<deform::FaceBinding>();
    b->name = "generated";
    b->mesh = std::make_shared<const Mesh>(p.face.mesh);
    b->face = p.face.layout;
    b->rest = p.face.rest;
    b->rigid_parts = deform::find_rigid_parts(p.face.mesh, p.face.rest);
    live::Face face(b, p.face.layout, deform::Method::Bids, {});
    ASSERT_GE(face.jaw_markers().size(), 3u);

    // The jaw: a rotation of 0.2 rad about a hinge 80 mm behind the mouth, and a small slide.
    Eigen::Isometry3d jaw = Eigen::Isometry3d::Identity();
    const Eigen::Vector3d hinge(0, -10, -80);
    jaw.translate(hinge + Eigen::Vector3d(0, -1.5, 1));
    jaw.rotate(Eigen::AngleAxisd(0.2, Eigen::Vector3d::UnitX()));
    jaw.translate(-hinge);
    Positions P = p.face.rest;
    for (int k = 0; k < P.rows(); ++k) {
        const Eigen::Vector3d x = P.row(k).transpose();
        const MarkerGroup g = p.face.layout[k].group;
        if (g == MarkerGroup::Chin || g == MarkerGroup::LipLower) P.row(k) = (jaw * x).transpose();
        else if (g == MarkerGroup::LipUpper) P.row(k) = (x + test::smooth_motion(x)).transpose();  // lips move
    }
    face.drive(frame_of(P));
    const Eigen::MatrixX3d& V = face.vertices();
    const Eigen::MatrixX3d& R = p.face.mesh.V;
    double lower = 0, still = 0, skin_moved = 0;
    for (int v : p.lower_teeth) lower = std::max(lower, (V.row(v) - (jaw * Eigen::Vector3d(R.row(v))).transpose()).norm());
    for (const auto* part : {&p.upper_teeth, &p.eye})
        for (int v : *part) still = std::max(still, (V.row(v) - R.row(v)).norm());
    for (int v = 0; v < p.upper_teeth.front(); ++v) skin_moved = std::max(skin_moved, (V.row(v) - R.row(v)).norm());
    EXPECT_LT(lower, 1e-6);
    EXPECT_EQ(still, 0.0);
    EXPECT_GT(skin_moved, 3.0);  // the lips did move
    for (const auto* part : {&p.upper_teeth, &p.lower_teeth, &p.eye}) EXPECT_LT(rigidity_error(*part, R, V), 0.01);
}

// Without Jaw / Chin / LipLower markers and with no marker below the top of the jaw part,
// there is nothing to fit: the part follows the head (stays at rest in mesh space).
TEST(FaceParts, JawPartsFollowTheHeadWithoutJawMarkers) {
    const test::PartsFace p = test::parts_face(true);
    std::vector<MarkerInfo> info;
    std::vector<int> rows;
    for (int k = 0; k < p.face.layout.size(); ++k)
        if (p.face.rest(k, 1) > 0) {
            info.push_back({p.face.layout[k].name, MarkerGroup::Other, std::nullopt});
            rows.push_back(k);
        }
    auto b = std::make_shared<deform::FaceBinding>();
    b->name = "generated";
    b->mesh = std::make_shared<const Mesh>(p.face.mesh);
    b->face = MarkerLayout(info);
    b->rest.resize(static_cast<Eigen::Index>(rows.size()), 3);
    for (size_t k = 0; k < rows.size(); ++k) b->rest.row(static_cast<Eigen::Index>(k)) = p.face.rest.row(rows[k]);
    b->rigid_parts = {RigidPart{"teeth lower", p.lower_teeth, RigidPart::Follows::jaw}};
    live::Face face(b, b->face, deform::Method::Bids, {});
    EXPECT_TRUE(face.jaw_markers().empty());
    Positions P = b->rest;
    P.col(1).array() -= 4;  // everything moves down
    face.drive(frame_of(P));
    for (int v : p.lower_teeth) EXPECT_EQ((face.vertices().row(v) - p.face.mesh.V.row(v)).norm(), 0.0) << v;
}

// ICT FaceKit: the parts found on it are its non-skin materials, the lower teeth are exactly
// the teeth its jawOpen shape moves, and every part keeps its shape while the lips move.
TEST(FaceParts, IctFaceKitPartsAreRigidWhileTheLipsMove) {
    MOFRAG_SHARED_DATA_OR_SKIP(neutral, "meshes/ict-facekit/generic_neutral_mesh.obj");
    const sim::FaceRig rig = sim::load_rig(neutral.parent_path());
    const auto binding = std::make_shared<const deform::FaceBinding>(live::rig_binding(rig));
    const Mesh& mesh = *binding->mesh;
    ASSERT_FALSE(mesh.group_names.empty());
    std::vector<std::set<std::string>> material(static_cast<size_t>(mesh.vertex_count()));
    for (Eigen::Index f = 0; f < mesh.F.rows(); ++f)
        for (int c = 0; c < 3; ++c)
            material[static_cast<size_t>(mesh.F(f, c))].insert(mesh.group_names[static_cast<size_t>(mesh.face_group[f])]);
    std::vector<char> rigid(static_cast<size_t>(mesh.vertex_count()), 0), jaw(rigid);
    for (const RigidPart& part : binding->rigid_parts)
        for (int v : part.vertices) {
            rigid[static_cast<size_t>(v)] = 1;
            jaw[static_cast<size_t>(v)] = part.follows == RigidPart::Follows::jaw;
        }
    const auto& jaw_open = rig.shape_deltas[static_cast<size_t>(*rig.shape_index("jawOpen"))];
    int teeth = 0, lower_teeth = 0;
    for (int v = 0; v < mesh.vertex_count(); ++v) {
        const auto& m = material[static_cast<size_t>(v)];
        if (m.count("M_Face") || m.count("M_BackHead")) {
            ASSERT_FALSE(rigid[static_cast<size_t>(v)]) << "skin vertex " << v;
            continue;
        }
        if (m.empty()) continue;
        ASSERT_TRUE(rigid[static_cast<size_t>(v)]) << "vertex " << v << " of " << *m.begin();
        if (m.count("M_Teeth")) {
            ++teeth;
            const bool moves = jaw_open.row(v).norm() > 1.0;  // mm, at weight 1
            lower_teeth += moves;
            EXPECT_EQ(jaw[static_cast<size_t>(v)] != 0, moves) << "tooth vertex " << v;
        }
    }
    EXPECT_GT(teeth, 4000);  // 4,412 vertices of M_Teeth faces (grep the OBJ)
    EXPECT_GT(lower_teeth, teeth / 3);

    live::Face face(binding, rig.layout, deform::Method::Bids, {});
    ASSERT_GE(face.jaw_markers().size(), 3u);
    const sim::ArkitWeights w{{"jawOpen", 0.4}, {"mouthSmile_L", 0.6}, {"mouthPucker", 0.3}};
    face.drive(frame_of(sim::marker_positions(rig, w)));
    const Eigen::MatrixX3d& V = face.vertices();
    double worst = 0;
    for (const RigidPart& part : binding->rigid_parts) {
        if (part.follows == RigidPart::Follows::skin) continue;  // the lashes ride the lids
        const double e = rigidity_error(part.vertices, mesh.V, V);
        worst = std::max(worst, e);
        EXPECT_LT(e, 0.01) << part.name;
    }
    // The lower teeth against the rig's own posed mesh (its jawOpen carries them).
    const Eigen::MatrixX3d posed = sim::posed_vertices(rig, w);
    double lower_err = 0, lower_motion = 0;
    for (int v = 0; v < mesh.vertex_count(); ++v)
        if (jaw[static_cast<size_t>(v)] && material[static_cast<size_t>(v)].count("M_Teeth")) {
            lower_err = std::max(lower_err, (V.row(v) - posed.row(v)).norm());
            lower_motion = std::max(lower_motion, (posed.row(v) - mesh.V.row(v)).norm());
        }
    std::printf("ICT: %zu parts, rigidity error %.2e mm; lower teeth %.2f mm from the posed rig (moved %.2f mm)\n",
                binding->rigid_parts.size(), worst, lower_err, lower_motion);
    // Skin markers do not move quite as the bone does: the fitted jaw is nearer the rig's
    // posed teeth than the rest pose is, not on them.
    EXPECT_LT(lower_err, lower_motion);
    // The jaw alone.
    const sim::ArkitWeights jaw_only{{"jawOpen", 0.4}};
    face.drive(frame_of(sim::marker_positions(rig, jaw_only)));
    const Eigen::MatrixX3d jaw_posed = sim::posed_vertices(rig, jaw_only);
    double jaw_err = 0;
    for (int v = 0; v < mesh.vertex_count(); ++v)
        if (jaw[static_cast<size_t>(v)] && material[static_cast<size_t>(v)].count("M_Teeth"))
            jaw_err = std::max(jaw_err, (face.vertices().row(v) - jaw_posed.row(v)).norm());
    std::printf("ICT: jawOpen 0.4 alone: lower teeth %.2f mm from the posed rig\n", jaw_err);
    EXPECT_LT(jaw_err, lower_motion);
}

namespace {

/// Per-vertex error (mm) of `V` against `truth` over `verts`: {median, max}.
std::pair<double, double> error_over(const std::vector<int>& verts, const Eigen::MatrixX3d& V, const Eigen::MatrixX3d& truth) {
    std::vector<double> e;
    for (int v : verts) e.push_back((V.row(v) - truth.row(v)).norm());
    if (e.empty()) return {0, 0};
    std::sort(e.begin(), e.end());
    return {e[e.size() / 2], e.back()};
}

}  // namespace

// ICT FaceKit, ground truth from its own shapes: with the cheeks and upper lip raised, the
// eyelids (the skin next to the eyes) of the ARKit mesh barely move. The live face keeps them
// on the eyes; the deformer alone drags them with the cheek markers below.
TEST(FaceParts, IctFaceKitEyelidsStayOnTheEyesWhileTheCheeksRise) {
    MOFRAG_SHARED_DATA_OR_SKIP(neutral, "meshes/ict-facekit/generic_neutral_mesh.obj");
    const sim::FaceRig rig = sim::load_rig(neutral.parent_path());
    const auto binding = std::make_shared<const deform::FaceBinding>(live::rig_binding(rig));
    live::Face face(binding, rig.layout, deform::Method::Bids, {});
    ASSERT_FALSE(face.eye_seam_vertices().empty());
    const sim::ArkitWeights w{{"mouthSmile_L", 1.0}, {"mouthSmile_R", 1.0}, {"mouthUpperUp_L", 0.8},
                              {"mouthUpperUp_R", 0.8}, {"jawOpen", 0.3}};
    const Positions P = sim::marker_positions(rig, w);
    face.drive(frame_of(P));
    const Eigen::MatrixX3d truth = sim::posed_vertices(rig, w);
    Eigen::MatrixX3d raw = binding->mesh->V;
    std::vector<SampleState> state(static_cast<size_t>(P.rows()), SampleState::Measured);
    auto deformer = deform::make_deformer(deform::Method::Bids, *binding, {});
    deformer->deform(P, state, raw);
    // The lid margin: seam vertices that stay with the head (weight below a half).
    std::vector<int> lids;
    for (size_t k = 0; k < face.eye_seam_vertices().size(); ++k)
        if (face.eye_seam_weights()[k] < 0.5) lids.push_back(face.eye_seam_vertices()[k]);
    ASSERT_GT(lids.size(), 100u);
    const auto [seam_median, seam_max] = error_over(lids, face.vertices(), truth);
    const auto [raw_median, raw_max] = error_over(lids, raw, truth);
    std::printf("ICT lids (%zu vertices) vs the posed rig: with the eye seam median %.2f max %.2f mm, "
                "deformer alone median %.2f max %.2f mm\n", lids.size(), seam_median, seam_max, raw_median, raw_max);
    EXPECT_LT(seam_max, raw_max);
    EXPECT_LT(seam_median, raw_median);
    EXPECT_LT(seam_median, 0.25 * raw_median);
}
