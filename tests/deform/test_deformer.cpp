#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <memory>

#include "core/error.h"
#include "deform/baselines.h"
#include "deform/bids.h"
#include "deform/deformer.h"
#include "deform/retarget.h"
#include "tests/deform/synthetic_face.h"

using namespace mofrag;
using namespace mofrag::deform;

namespace {

std::vector<SampleState> all_valid(int n) { return std::vector<SampleState>(static_cast<size_t>(n), SampleState::Measured); }

std::string error_of(const std::function<void()>& f) {
    try {
        f();
    } catch (const Error& e) {
        return e.what();
    }
    return "";
}

// The jaw opens on a synthetic face: every marker below the slit but the mouth corners moves
// `drop` down (the ground truth of the tests below), through the BIDs deformer.
struct OpenJaw {
    static inline const Eigen::RowVector3d drop{0, -8, 0};
    std::unique_ptr<Deformer> owner;
    const BidsDeformer* bids = nullptr;
    Eigen::MatrixX3d V;  // the deformed mesh
};

OpenJaw open_jaw(const test::SyntheticFace& f) {
    OpenJaw o;
    o.owner = make_deformer(Method::Bids, f.mesh, f.layout, f.rest);
    o.bids = dynamic_cast<const BidsDeformer*>(o.owner.get());
    const double slit = f.mouth_y - f.step / 2;
    Positions P = f.rest;
    for (int i = 0; i < f.layout.size(); ++i)
        if (f.rest(i, 1) < slit && f.layout[i].group != MarkerGroup::Other) P.row(i) += OpenJaw::drop;
    o.V.resize(f.mesh.V.rows(), 3);
    o.owner->deform(P, all_valid(f.layout.size()), o.V);
    return o;
}

}  // namespace

class EveryMethod : public ::testing::TestWithParam<Method> {};

TEST_P(EveryMethod, IdentityFrameReproducesTheMesh) {
    const auto f = test::synthetic_face();
    auto d = make_deformer(GetParam(), f.mesh, f.layout, f.rest);
    Eigen::MatrixX3d V(f.mesh.V.rows(), 3);
    d->deform(f.rest, all_valid(f.layout.size()), V);
    EXPECT_LT((V - f.mesh.V).cwiseAbs().maxCoeff(), 1e-6);
}

TEST_P(EveryMethod, RigidMotionOfAllMarkersMovesTheMeshRigidly) {
    const auto f = test::synthetic_face();
    auto d = make_deformer(GetParam(), f.mesh, f.layout, f.rest);
    const Eigen::Matrix3d R = Eigen::AngleAxisd(0.3, Eigen::Vector3d(0.2, 1, 0.1).normalized()).toRotationMatrix();
    const Eigen::RowVector3d t(5, 12, -3);
    const Positions P = (f.rest * R.transpose()).rowwise() + t;
    Eigen::MatrixX3d V(f.mesh.V.rows(), 3);
    d->deform(P, all_valid(f.layout.size()), V);
    const Eigen::MatrixX3d expect = (f.mesh.V * R.transpose()).rowwise() + t;
    EXPECT_LT((V - expect).cwiseAbs().maxCoeff(), 1e-6);
}

TEST_P(EveryMethod, InvalidMarkersHoldTheirLastValidPositionAndNeverGiveNaN) {
    const auto f = test::synthetic_face();
    auto d = make_deformer(GetParam(), f.mesh, f.layout, f.rest);
    auto ref = make_deformer(GetParam(), f.mesh, f.layout, f.rest);
    const int n = f.layout.size();
    Positions P1 = f.rest;
    for (int i = 0; i < n; ++i) P1.row(i) += test::smooth_motion(f.rest.row(i).transpose()).transpose();
    Eigen::MatrixX3d V(f.mesh.V.rows(), 3), Vref(f.mesh.V.rows(), 3);
    d->deform(P1, all_valid(n), V);
    // Frame 2: marker 3 occluded with garbage, marker 5 "measured" but NaN.
    Positions P2 = P1 * 1.01;
    auto st = all_valid(n);
    st[3] = SampleState::Occluded;
    P2.row(3).setConstant(std::nan(""));
    P2(5, 1) = std::nan("");
    d->deform(P2, st, V);
    ASSERT_TRUE(V.allFinite());
    Positions P2held = P2;
    P2held.row(3) = P1.row(3);
    P2held.row(5) = P1.row(5);
    ref->deform(P2held, all_valid(n), Vref);
    EXPECT_LT((V - Vref).cwiseAbs().maxCoeff(), 1e-9);
}

INSTANTIATE_TEST_SUITE_P(Deform, EveryMethod, ::testing::Values(Method::Bids, Method::Rbf, Method::Linear),
                         [](const auto& info) { return std::string(method_name(info.param)); });

TEST(Bids, LipVerticesAttachToTheirOwnLipAndFollowIt) {
    const auto f = test::synthetic_face();
    // Ground truth: the jaw opens, everything below the slit moves 8 mm down.
    const double slit = f.mouth_y - f.step / 2;
    const OpenJaw o = open_jaw(f);
    ASSERT_NE(o.bids, nullptr);
    int upper = 0, lower = 0;
    double worst_upper = 0, worst_lower = 0;
    for (int v = 0; v < f.mesh.vertex_count(); ++v) {
        const double x = f.mesh.V(v, 0), y = f.mesh.V(v, 1);
        if (std::abs(x) > 16 || std::abs(y - slit) > 4) continue;  // lip vertices within 4 mm of the slit
        const bool is_upper = y > slit;
        const Eigen::Vector3i m = o.bids->surface().macro_markers(o.bids->attachments()[static_cast<size_t>(v)].patch);
        for (int c = 0; c < 3; ++c)
            EXPECT_NE(f.layout[m[c]].group, is_upper ? MarkerGroup::LipLower : MarkerGroup::LipUpper)
                << "vertex " << v << " attached across the mouth";
        const Eigen::RowVector3d disp = o.V.row(v) - f.mesh.V.row(v);
        if (is_upper) {
            ++upper;
            worst_upper = std::max(worst_upper, disp.norm());
        } else {
            ++lower;
            worst_lower = std::max(worst_lower, (disp - OpenJaw::drop).norm());
        }
    }
    EXPECT_GT(upper, 20);
    EXPECT_GT(lower, 20);
    EXPECT_LT(worst_upper, 1.0) << "upper lip was dragged by the jaw";
    EXPECT_LT(worst_lower, 1.0) << "lower lip did not follow the jaw";
}

// The inside of the lower lip curled back behind the upper lip, and the upper teeth behind it
// too (the ICT FaceKit's mouth): the jaw opens, and the lip's inside goes down with the lower
// lip (ground truth: 8 mm down, as every lower marker), though the nearest control triangles
// and the nearest vertices on the surface are the upper lip's and the teeth that ride it.
TEST(Bids, LipsInsideBehindTheOtherLipFollowsItsOwnLip) {
    const auto m = test::synthetic_face_with_mouth_inside();
    const auto& f = m.face;
    const OpenJaw o = open_jaw(f);
    ASSERT_NE(o.bids, nullptr);
    double worst = 0, mean = 0;
    int n = 0;
    for (int v : m.lip_inside) {
        // Away from the corners (12 mm and more), which stay where they are (as the lips' do).
        if (std::abs(f.mesh.V(v, 0)) > 16) continue;
        ++n;
        const Eigen::Vector3i c = o.bids->surface().macro_markers(o.bids->attachments()[static_cast<size_t>(v)].patch);
        for (int k = 0; k < 3; ++k)
            EXPECT_NE(f.layout[c[k]].group, MarkerGroup::LipUpper) << "vertex " << v << " of the lower lip rides the upper lip";
        const double e = (o.V.row(v) - f.mesh.V.row(v) - OpenJaw::drop).norm();
        worst = std::max(worst, e);
        mean += e;
    }
    ASSERT_GT(n, 50);
    mean /= n;
    // The teeth behind the upper lip stay with it (they ride its triangles).
    double teeth = 0;
    for (int v : m.teeth) teeth = std::max(teeth, (o.V.row(v) - f.mesh.V.row(v)).norm());
    std::printf("lower lip's inside: mean error %.2f mm, worst %.2f mm (of the 8 mm drop); upper teeth moved %.2f mm\n",
                mean, worst, teeth);
    EXPECT_LT(worst, 2.0);
    EXPECT_LT(mean, 1.0);
    EXPECT_LT(teeth, 1.0);
}

// The per-thread blocks (each with its own copy of the surface, field anchors evaluated in
// every block that uses them) change nothing: any thread count gives the same bits, on a
// mesh with vertices inside the surface, in the fall-off band and fully rigid.
TEST(Bids, EveryThreadCountGivesBitIdenticalOutput) {
    auto f = test::synthetic_face();
    {  // and a second copy of the cap far behind it: rigid rows
        const Eigen::Index nv = f.mesh.V.rows(), nf = f.mesh.F.rows();
        Mesh m;
        m.V.resize(2 * nv, 3);
        m.V << f.mesh.V, f.mesh.V.rowwise() + Eigen::RowVector3d(0, 0, -400);
        m.F.resize(2 * nf, 3);
        m.F << f.mesh.F, f.mesh.F.array() + static_cast<int>(nv);
        f.mesh = m;
    }
    int inside = 0, band = 0, rigid = 0;
    {
        const BidsDeformer probe(f.mesh, control_triangulation(f.layout, f.rest), f.rest, DeformOptions{}, &f.layout);
        for (const SurfaceAttachment& a : probe.attachments()) {
            const bool off = std::hypot(a.offset.x(), a.offset.y()) > 1e-6;
            (a.weight <= 0 ? rigid : off ? band : inside) += 1;
        }
    }
    ASSERT_GT(inside, 100);
    ASSERT_GT(band, 100);
    ASSERT_GT(rigid, 100);
    const int n = f.layout.size();
    Positions P = f.rest;
    for (int i = 0; i < n; ++i) P.row(i) += test::smooth_motion(f.rest.row(i).transpose()).transpose();
    std::vector<SampleState> state = all_valid(n);
    state[3] = SampleState::Occluded;
    std::vector<Eigen::MatrixX3d> out;
    for (const int threads : {1, 2, 3, 5}) {
        DeformOptions o;
        o.threads = threads;
        auto d = make_deformer(Method::Bids, f.mesh, f.layout, f.rest, o);
        Eigen::MatrixX3d V(f.mesh.V.rows(), 3);
        d->deform(P, all_valid(n), V);
        d->deform(P * 1.01, state, V);  // a second frame, one marker held
        ASSERT_TRUE(V.allFinite());
        out.push_back(V);
    }
    for (size_t k = 1; k < out.size(); ++k) EXPECT_EQ((out[k] - out[0]).cwiseAbs().maxCoeff(), 0.0) << "run " << k;
    EXPECT_GT((out[0] - f.mesh.V).cwiseAbs().maxCoeff(), 1.0);  // it did move
}

// A mesh nowhere near the markers (every vertex beyond the surface, none inside): no crash,
// and the rows follow the markers' rigid motion.
TEST(Bids, MeshEntirelyOutsideTheSurfaceFollowsTheRigidMotion) {
    auto f = test::synthetic_face();
    Mesh far = f.mesh;
    far.V.col(2).array() += 5000.0;
    auto d = make_deformer(Method::Bids, far, f.layout, f.rest);
    const Eigen::Matrix3d R = Eigen::AngleAxisd(0.2, Eigen::Vector3d::UnitY()).toRotationMatrix();
    const Eigen::RowVector3d t(3, -2, 1);
    const Positions P = (f.rest * R.transpose()).rowwise() + t;
    Eigen::MatrixX3d V(far.V.rows(), 3);
    d->deform(P, all_valid(f.layout.size()), V);
    ASSERT_TRUE(V.allFinite());
    const Eigen::MatrixX3d expect = (far.V * R.transpose()).rowwise() + t;
    EXPECT_LT((V - expect).cwiseAbs().maxCoeff(), 1e-6);
}

TEST(Rbf, AffineMarkerMotionIsReproducedExactly) {
    const auto f = test::synthetic_face();
    auto d = make_deformer(Method::Rbf, f.mesh, f.layout, f.rest);
    Eigen::Matrix3d A;
    A << 1.1, 0.05, 0, -0.02, 0.95, 0.1, 0.03, 0, 1.2;
    const Eigen::RowVector3d t(1, 2, 3);
    const Positions P = (f.rest * A.transpose()).rowwise() + t;
    Eigen::MatrixX3d V(f.mesh.V.rows(), 3);
    d->deform(P, all_valid(f.layout.size()), V);
    const Eigen::MatrixX3d expect = (f.mesh.V * A.transpose()).rowwise() + t;
    EXPECT_LT((V - expect).cwiseAbs().maxCoeff(), 1e-6);
}

TEST(Retarget, WarpReproducesASimilarityTransformEverywhere) {
    const auto f = test::synthetic_face();
    const Eigen::Matrix3d R = Eigen::AngleAxisd(0.7, Eigen::Vector3d(0, 1, 0)).toRotationMatrix();
    const double scale = 1.3;
    const Eigen::RowVector3d t(100, 0, -20);
    // A few labelled points: every fourth marker.
    Positions src(0, 3), dst(0, 3);
    for (Eigen::Index i = 0; i < f.rest.rows(); i += 4) {
        src.conservativeResize(src.rows() + 1, 3);
        dst.conservativeResize(dst.rows() + 1, 3);
        src.row(src.rows() - 1) = f.rest.row(i);
        dst.row(dst.rows() - 1) = scale * f.rest.row(i) * R.transpose() + t;
    }
    RetargetWarp w(src, dst);
    Positions out;
    w.apply(f.rest, out);
    const Positions expect = ((scale * f.rest) * R.transpose()).rowwise() + t;
    EXPECT_LT((out - expect).cwiseAbs().maxCoeff(), 1e-6);
}

TEST(Retarget, WarpInterpolatesItsPoints) {
    const auto f = test::synthetic_face();
    Positions dst = f.rest;
    for (Eigen::Index i = 0; i < dst.rows(); ++i) dst.row(i) += test::smooth_motion(2 * f.rest.row(i).transpose()).transpose();
    RetargetWarp w(f.rest, dst);
    Positions out;
    w.apply(f.rest, out);
    EXPECT_LT((out - dst).cwiseAbs().maxCoeff(), 1e-6);
}

TEST(BadInput, MeshWithNaNOrNoFaces) {
    const auto f = test::synthetic_face();
    Mesh nan_mesh = f.mesh;
    nan_mesh.V(17, 1) = std::nan("");
    EXPECT_NE(error_of([&] { make_deformer(Method::Bids, nan_mesh, f.layout, f.rest); }).find("vertex 17 has a non-finite"),
              std::string::npos);
    Mesh no_faces = f.mesh;
    no_faces.F.resize(0, 3);
    for (Method m : {Method::Bids, Method::Rbf, Method::Linear})
        EXPECT_NE(error_of([&] { make_deformer(m, no_faces, f.layout, f.rest); }).find("no faces"), std::string::npos);
}

TEST(BadInput, CollinearMarkers) {
    const auto f = test::synthetic_face();
    Positions line = f.rest;
    for (Eigen::Index i = 0; i < line.rows(); ++i) line.row(i) = Eigen::RowVector3d(2.0 * i, 1.0 * i, -0.5 * i);
    for (Method m : {Method::Bids, Method::Rbf, Method::Linear}) {
        const std::string e = error_of([&] { make_deformer(m, f.mesh, f.layout, line); });
        EXPECT_NE(e.find("collinear"), std::string::npos) << e;
    }
}

TEST(BadInput, LayoutTriangulationProblemsNameTheMarkers) {
    const auto f = test::synthetic_face();
    MarkerLayout layout = f.layout;
    // ul0 (row 0) and ll0 (row 1) with m0: spans the mouth.
    layout.triangles.resize(1, 3);
    layout.triangles << 0, 1, layout.size() - 1;
    std::string e = error_of([&] { make_deformer(Method::Bids, f.mesh, layout, f.rest); });
    EXPECT_NE(e.find("ul0"), std::string::npos) << e;
    EXPECT_NE(e.find("mouth"), std::string::npos) << e;
    // An edge in three triangles.
    const int a = layout.size() - 1, b = layout.size() - 2, c = layout.size() - 3, d = layout.size() - 4, g = layout.size() - 5;
    layout.triangles.resize(3, 3);
    layout.triangles << a, b, c, b, a, d, a, b, g;
    e = error_of([&] { make_deformer(Method::Bids, f.mesh, layout, f.rest); });
    EXPECT_TRUE(e.find("shared by 3") != std::string::npos || e.find("folded") != std::string::npos) << e;
    EXPECT_NE(e.find(layout[a].name), std::string::npos) << e;
    // Rest positions count mismatch.
    Positions fewer = f.rest.topRows(5);
    e = error_of([&] { make_deformer(Method::Bids, f.mesh, f.layout, fewer); });
    EXPECT_NE(e.find("rest positions"), std::string::npos) << e;
}

TEST(Options, RejectBadValues) {
    DeformOptions o;
    std::string why;
    EXPECT_TRUE(o.valid(&why));
    o.falloff_end = o.falloff_start;
    EXPECT_FALSE(o.valid(&why));
    EXPECT_NE(why.find("falloff_end"), std::string::npos);
    EXPECT_EQ(method_from_name("rbf"), Method::Rbf);
    EXPECT_EQ(method_from_name("nope"), std::nullopt);
}
