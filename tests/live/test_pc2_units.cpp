// Point caches in the mesh's units and the head's motion beside them (or baked in): a take of
// the procedural rig at rest moved by a known rigid head motion, so every frame's face is the
// neutral mesh and the head motion is the generator's.
#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

#include "core/error.h"
#include "live/offline.h"
#include "replay/c3d.h"
#include "replay/layout_json.h"
#include "replay/obj.h"
#include "replay/pc2.h"
#include "sim/face_rig.h"
#include "tests/live/fixture.h"
#include "tests/support/test_support.h"

using namespace mofrag;
namespace fs = std::filesystem;
using test::rig;
using test::face;

namespace {

// The rig at rest for `frames` frames, moved by head_pose_at (capture space, mm).
test::RigTake rest_take(int frames, double rate_hz) {
    test::RigTake rt = test::rig_take(rig(), frames, rate_hz, false);
    Positions P;
    sim::marker_positions(rig(), Eigen::VectorXd::Zero(rig().shape_count()), P);
    for (int k = 0; k < frames; ++k) {
        MarkerFrame& f = rt.take.frames[static_cast<size_t>(k)];
        for (Eigen::Index i = 0; i < P.rows(); ++i) f.set(static_cast<int>(i), rt.pose[static_cast<size_t>(k)] * Eigen::Vector3d(P.row(i).transpose()));
    }
    return rt;
}

live::EngineOptions stabilised() {
    live::EngineOptions eo = live::clean_input_options();
    eo.pipeline.stabilize = true;
    eo.deform.unfold = false;
    return eo;
}

struct HeadRow {
    long long sample = 0, frame = 0;
    Eigen::Quaterniond q;
    Eigen::Vector3d t;
};

std::vector<HeadRow> read_head_csv(const fs::path& p) {
    std::ifstream in(p);
    std::string line;
    std::getline(in, line);
    EXPECT_EQ(line, "sample,frame,qx,qy,qz,qw,tx,ty,tz");
    std::vector<HeadRow> rows;
    while (std::getline(in, line)) {
        std::replace(line.begin(), line.end(), ',', ' ');
        std::istringstream f(line);
        HeadRow r;
        double x, y, z, w;
        f >> r.sample >> r.frame >> x >> y >> z >> w >> r.t.x() >> r.t.y() >> r.t.z();
        r.q = Eigen::Quaterniond(w, x, y, z);
        rows.push_back(r);
    }
    return rows;
}

}  // namespace

TEST(Pc2Units, RestFramesInCentimetresAndTheHeadMotionBeside) {
    const int n = 30;
    const test::RigTake rt = rest_take(n, 120);
    const fs::path dir = test::temp_dir("pc2_units");
    live::Pc2Output out;
    out.mm_per_unit = 10;
    out.head_csv = dir / "face.head.csv";
    live::write_face_pc2(rt.take, face(), dir / "face.pc2", stabilised(), out);
    const auto frames = replay::read_pc2(dir / "face.pc2");
    ASSERT_EQ(frames.size(), static_cast<size_t>(n));
    const Eigen::MatrixX3d neutral_cm = rig().neutral.V / 10.0;
    for (int k : {0, n / 2, n - 1}) EXPECT_LT((frames[static_cast<size_t>(k)] - neutral_cm).cwiseAbs().maxCoeff(), 2e-3) << k;
    const auto head = read_head_csv(out.head_csv);
    ASSERT_EQ(head.size(), static_cast<size_t>(n));
    for (int k = 0; k < n; ++k) {
        const Eigen::Isometry3d truth = rt.pose[0].inverse() * rt.pose[static_cast<size_t>(k)];
        const HeadRow& h = head[static_cast<size_t>(k)];
        EXPECT_EQ(h.sample, k);
        EXPECT_EQ(h.frame, rt.take.frames[static_cast<size_t>(k)].index);
        EXPECT_NEAR(std::abs(h.q.dot(Eigen::Quaterniond(truth.linear()))), 1.0, 1e-6) << k;
        EXPECT_LT((h.t - truth.translation() / 10.0).norm(), 1e-3) << k;  // cm
    }
    // The motion is not trivial: by the last frame the head has turned about 1° and moved 1 mm.
    EXPECT_GT(Eigen::AngleAxisd(head.back().q).angle(), 0.01);
    EXPECT_GT(head.back().t.norm(), 0.05);
}

TEST(Pc2Units, WithHeadBakesTheKnownRigidMotionIntoTheCache) {
    const int n = 30;
    const test::RigTake rt = rest_take(n, 120);
    const fs::path dir = test::temp_dir("pc2_units");
    live::Pc2Output out;
    out.mm_per_unit = 1000;  // m
    out.with_head = true;
    live::write_face_pc2(rt.take, face(), dir / "face.pc2", stabilised(), out);
    const auto frames = replay::read_pc2(dir / "face.pc2");
    ASSERT_EQ(frames.size(), static_cast<size_t>(n));
    for (int k : {0, n / 2, n - 1}) {
        const Eigen::Isometry3d H = rt.pose[0].inverse() * rt.pose[static_cast<size_t>(k)];
        const Eigen::MatrixX3d want = ((rig().neutral.V * H.linear().transpose()).rowwise() + H.translation().transpose()) / 1000.0;
        EXPECT_LT((frames[static_cast<size_t>(k)] - want).cwiseAbs().maxCoeff(), 2e-6) << k;  // 2 µm in metres
    }
}

namespace {

struct DeformFiles {
    fs::path dir, mesh, layout, take;
};

// The rig's neutral and layout as files and a head-space take at rest (what `deform --mesh`
// drives: markers already in the mesh's frame).
DeformFiles deform_files() {
    DeformFiles f;
    f.dir = test::temp_dir("pc2_cli");
    f.mesh = f.dir / "neutral.obj";
    f.layout = f.dir / "layout.json";
    f.take = f.dir / "take.c3d";
    replay::write_obj(f.mesh, rig().neutral);
    replay::write_layout_json(f.layout, rig().layout);
    test::RigTake rt = test::rig_take(rig(), 8, 120, false);
    Positions P;
    sim::marker_positions(rig(), Eigen::VectorXd::Zero(rig().shape_count()), P);
    for (auto& fr : rt.take.frames) fr.P = P;
    replay::write_c3d(f.take, rt.take);
    return f;
}

std::string deform_cmd(const DeformFiles& f, const std::string& extra) {
    return test::mofrag_binary().string() + " deform --mesh " + f.mesh.string() + " --layout " + f.layout.string() +
           " --markers " + f.take.string() + " --no-unfold " + extra;
}

}  // namespace

TEST(Pc2Units, DeformCommandWritesTheUnitsAskedForAndSaysWhenTheMeshsAreUnknown) {
    const DeformFiles f = deform_files();
    auto r = test::run_command(deform_cmd(f, "--units cm --out " + (f.dir / "cm.pc2").string()));
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_EQ(r.err.find("note"), std::string::npos) << r.err;
    auto frames = replay::read_pc2(f.dir / "cm.pc2");
    ASSERT_EQ(frames.size(), 8u);
    EXPECT_LT((frames[0] - rig().neutral.V / 10.0).cwiseAbs().maxCoeff(), 1e-3);
    // No binding: the mesh's units are not known, so mm, and one line says so.
    r = test::run_command(deform_cmd(f, "--out " + (f.dir / "mm.pc2").string()));
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_NE(r.err.find("mofrag: note: the mesh's units are not known without --binding"), std::string::npos) << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    frames = replay::read_pc2(f.dir / "mm.pc2");
    ASSERT_EQ(frames.size(), 8u);
    EXPECT_LT((frames[0] - rig().neutral.V).cwiseAbs().maxCoeff(), 1e-3);
    EXPECT_FALSE(fs::exists(f.dir / "mm.head.csv"));  // no head motion without a binding
    r = test::run_command(deform_cmd(f, "--units inch --out " + (f.dir / "x.pc2").string()));
    EXPECT_EQ(r.exit_code, 2);
    EXPECT_EQ(r.err, "mofrag: --units must be mm, cm, m or mesh, not 'inch'\n");
    r = test::run_command(deform_cmd(f, "--with-head --out " + (f.dir / "x.pc2").string()));
    EXPECT_EQ(r.exit_code, 2);
    EXPECT_NE(r.err.find("--with-head needs --binding"), std::string::npos) << r.err;
}

TEST(DeformJobOptions, ANeutralFrameWithABindingIsRefusedNotIgnored) {
    // The binding carries its own rest pose; a --neutral-frame beside it would be silently
    // unused, so it is a usage error before anything is read or written.
    const auto dir = mofrag::test::temp_dir("deform_binding_neutral");
    mofrag::live::DeformJob job;
    job.binding = dir / "face.binding.json";
    job.markers = dir / "take.c3d";
    job.neutral_frame = 3;
    job.out = dir / "out.pc2";
    try {
        mofrag::live::deform_take(job);
        FAIL() << "expected a usage error";
    } catch (const mofrag::UsageError& e) {
        EXPECT_NE(std::string(e.what()).find("--neutral-frame does not go with it"), std::string::npos) << e.what();
    }
    EXPECT_FALSE(std::filesystem::exists(job.out));
}
