// The face stage's unfolding: skin that folds over is relaxed until it unfolds, and skin that
// does not fold is left exactly as the deformer made it.
#include <gtest/gtest.h>

#include <cmath>

#include "live/face.h"
#include "live/offline.h"
#include "replay/c3d.h"
#include "replay/pc2.h"
#include "sim/face_rig.h"
#include "tests/live/fixture.h"
#include "tests/live/real_take.h"
#include "tests/support/test_support.h"

namespace mofrag {
namespace {

namespace fs = std::filesystem;

// Triangles of `V` turned over against their rest normals; with `skip`, triangles with a
// corner in it are not counted.
int turned_triangles(const Mesh& rest, const Eigen::MatrixX3d& V, const std::vector<char>* skip = nullptr) {
    int n = 0;
    for (Eigen::Index t = 0; t < rest.F.rows(); ++t) {
        if (skip && ((*skip)[rest.F(t, 0)] || (*skip)[rest.F(t, 1)] || (*skip)[rest.F(t, 2)])) continue;
        const Eigen::Vector3d a0 = rest.V.row(rest.F(t, 0)), b0 = rest.V.row(rest.F(t, 1)), c0 = rest.V.row(rest.F(t, 2));
        const Eigen::Vector3d a = V.row(rest.F(t, 0)), b = V.row(rest.F(t, 1)), c = V.row(rest.F(t, 2));
        if ((b - a).cross(c - a).dot((b0 - a0).cross(c0 - a0)) < 0) ++n;
    }
    return n;
}

TEST(FaceUnfold, ProceduralRigAgainstItsTrueMeshes) {
    const auto& rig = test::rig();
    deform::DeformOptions off;
    off.unfold = false;
    live::Face plain(test::face(), rig.layout, deform::Method::Bids, off);
    deform::DeformOptions on;
    on.unfold = true;  // off by default
    live::Face unfolded(test::face(), rig.layout, deform::Method::Bids, on);
    const test::RigTake rt = test::rig_take(rig, 240, 120, false);
    // The lips are left to fold (pressed together they do): vertices whose nearest marker is a
    // lip marker.
    std::vector<char> lips(static_cast<size_t>(rig.neutral.vertex_count()), 0);
    for (int v = 0; v < rig.neutral.vertex_count(); ++v) {
        double best = 1e300;
        MarkerGroup g = MarkerGroup::Other;
        for (int k = 0; k < test::face()->face.size(); ++k) {
            const double d = (rig.neutral.V.row(v) - test::face()->rest.row(k)).squaredNorm();
            if (d < best) best = d, g = test::face()->face[k].group;
        }
        lips[static_cast<size_t>(v)] = g == MarkerGroup::LipUpper || g == MarkerGroup::LipLower;
    }
    double err_plain = 0, err_unfold = 0;
    int turned_plain = 0, turned_unfold = 0, turned_truth = 0, off_lips_plain = 0, off_lips_unfold = 0;
    Positions P;
    for (size_t k = 0; k < rt.weights.size(); k += 8) {
        sim::marker_positions(rig, rt.weights[k], P);
        MarkerFrame f(rig.layout.size());
        for (int i = 0; i < P.rows(); ++i) f.set(i, Eigen::Vector3d(P.row(i).transpose()));
        plain.drive(f);
        unfolded.drive(f);
        const Eigen::MatrixX3d truth = sim::posed_vertices(rig, rt.weights[k]);
        err_plain += (plain.vertices() - truth).rowwise().norm().mean();
        err_unfold += (unfolded.vertices() - truth).rowwise().norm().mean();
        turned_plain += turned_triangles(rig.neutral, plain.vertices());
        turned_unfold += turned_triangles(rig.neutral, unfolded.vertices());
        turned_truth += turned_triangles(rig.neutral, truth);
        off_lips_plain += turned_triangles(rig.neutral, plain.vertices(), &lips);
        off_lips_unfold += turned_triangles(rig.neutral, unfolded.vertices(), &lips);
    }
    std::printf("procedural rig: mean vertex error %.4f mm plain, %.4f mm unfolded; turned triangles %d plain, %d unfolded "
                "(%d and %d off the lips), %d in the truth\n",
                err_plain / 30, err_unfold / 30, turned_plain, turned_unfold, off_lips_plain, off_lips_unfold, turned_truth);
    // Unfolding takes out the deformer's folds off the lips and is no farther from the true meshes.
    EXPECT_GT(off_lips_plain, 0) << "the take should fold off the lips for this test to mean anything";
    EXPECT_EQ(off_lips_unfold, 0);
    EXPECT_LE(turned_unfold, turned_plain);
    EXPECT_LE(err_unfold, err_plain * 1.01);
}

// The real facial take bound to the ICT FaceKit: at its largest expressions the cheeks rise
// far more than the nose and the skin beside the nose folds over. Every 20th frame, the
// triangles turned over with and without unfolding.
TEST(FaceUnfold, RealTakeOnTheIctFaceKitFoldsFarLess) {
    MOFRAG_SHARED_DATA_OR_SKIP(take_path, "c3d/sample_29__Facial-Sing.c3d");
    MOFRAG_SHARED_DATA_OR_SKIP(mesh_path, "meshes/ict-facekit/generic_neutral_mesh.obj");
    auto bound = test::bind_real_take(take_path, mesh_path, "unfold_real");
    ASSERT_TRUE(bound.face) << bound.error;
    const auto& dir = bound.dir;
    const auto face = bound.face;
    Take take = std::move(bound.take);
    Take some = take;
    some.frames.clear();
    for (size_t k = 0; k < take.frames.size(); k += 20) some.frames.push_back(take.frames[k]);
    replay::write_c3d(dir / "some.c3d", some);
    // Unfolding never moves the rigid parts (teeth, gums and tongue, cut where the jaw meets
    // the head, turn triangles over as the jaw opens): their triangles are not counted (on the
    // ICT FaceKit the rigid parts are pieces of their own, so no skin triangle touches them).
    std::vector<char> rigid(static_cast<size_t>(face->mesh->vertex_count()), 0);
    for (const auto& part : face->rigid_parts)
        for (int v : part.vertices) rigid[static_cast<size_t>(v)] = 1;
    int turned[2] = {0, 0};
    for (int u = 0; u < 2; ++u) {
        live::DeformJob job;
        job.binding = dir / "b.json";
        job.markers = dir / "some.c3d";
        job.out = dir / (u ? "unfolded.pc2" : "plain.pc2");
        job.unfold = u == 1;
        live::deform_take(job);
        for (const auto& V : replay::read_pc2(job.out)) turned[u] += turned_triangles(*face->mesh, V, &rigid);
    }
    std::printf("real take, %zu frames: %d skin triangles turned over plain, %d unfolded\n", some.frames.size(), turned[0], turned[1]);
    RecordProperty("turned_plain", turned[0]);
    RecordProperty("turned_unfolded", turned[1]);
    EXPECT_GT(turned[0], 1000);  // about 66 a frame over the sampled frames
    EXPECT_LT(turned[1], turned[0] / 2);
}

}  // namespace
}  // namespace mofrag
