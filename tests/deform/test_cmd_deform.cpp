// End-to-end: `mofrag deform` on generated inputs written with the replay formats.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <fstream>
#include <nlohmann/json.hpp>

#include "replay/c3d.h"
#include "replay/layout_json.h"
#include "replay/obj.h"
#include "replay/pc2.h"
#include "tests/deform/synthetic_face.h"
#include "tests/support/test_support.h"

using namespace mofrag;

namespace {

struct Inputs {
    std::filesystem::path dir, mesh, layout, take;
    test::SyntheticFace face;
    std::vector<Eigen::Matrix3d> R;
    std::vector<Eigen::RowVector3d> t;
};

// Row k moves every marker rigidly by (R_k, t_k); row `rest_row` is the rest pose. The take's
// frames are numbered from `first_frame`.
Inputs write_inputs(bool drop_marker = false, std::int64_t first_frame = 1, int rest_row = 0) {
    Inputs in;
    in.dir = test::temp_dir("deform_cmd");
    in.face = test::synthetic_face();
    in.mesh = in.dir / "neutral.obj";
    in.layout = in.dir / "layout.json";
    in.take = in.dir / "take.c3d";
    replay::write_obj(in.mesh, in.face.mesh);
    replay::write_layout_json(in.layout, in.face.layout);
    Take take;
    take.rate_hz = 100;
    take.first_frame = first_frame;
    std::vector<MarkerInfo> names = in.face.layout.markers();
    if (drop_marker) names[3].name = "renamed";
    take.layout = MarkerLayout(names);
    for (int k = 0; k < 4; ++k) {
        const int p = k - rest_row;
        const Eigen::Matrix3d R = Eigen::AngleAxisd(0.1 * p, Eigen::Vector3d(0.3, 1, 0.2).normalized()).toRotationMatrix();
        const Eigen::RowVector3d t(2.0 * p, -1.0 * p, 0.5 * p);
        in.R.push_back(R);
        in.t.push_back(t);
        MarkerFrame f(in.face.layout.size());
        f.index = first_frame + k;
        f.source_time_s = k / take.rate_hz;
        for (int i = 0; i < in.face.layout.size(); ++i)
            f.set(i, (in.face.rest.row(i) * R.transpose() + t).transpose());
        take.frames.push_back(f);
    }
    replay::write_c3d(in.take, take);
    return in;
}

std::string args(const Inputs& in) {
    return test::mofrag_binary().string() + " deform --mesh " + in.mesh.string() + " --layout " + in.layout.string() +
           " --markers " + in.take.string();
}

}  // namespace

TEST(DeformCommand, WritesAPointCacheThatFollowsTheMarkersAndTheControlSurface) {
    if (!std::filesystem::exists(test::mofrag_binary())) GTEST_SKIP() << "mofrag binary not built";
    const Inputs in = write_inputs();
    const auto out = in.dir / "out.pc2", surf = in.dir / "surface.json";
    const auto r = test::run_command(args(in) + " --out " + out.string() + " --surface-out " + surf.string() +
                                     " --surface-frames 3 --json");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const auto summary = nlohmann::json::parse(r.out);
    EXPECT_EQ(summary["frames"], 4);
    replay::Pc2Header h;
    const auto frames = replay::read_pc2(out, &h);
    ASSERT_EQ(frames.size(), 4u);
    for (size_t k = 0; k < frames.size(); ++k) {
        const Eigen::MatrixX3d expect = (in.face.mesh.V * in.R[k].transpose()).rowwise() + in.t[k];
        EXPECT_LT((frames[k] - expect).cwiseAbs().maxCoeff(), 1e-3) << "frame " << k;  // PC2 stores floats
    }
    std::ifstream sj(surf);
    const auto s = nlohmann::json::parse(sj);
    ASSERT_EQ(s["frames"].size(), 2u);
    EXPECT_EQ(s["order"], "b300,b210,b201,b120,b111,b102,b030,b021,b012,b003");
    for (size_t f = 0; f < 2; ++f) {
        const int number = s["frames"][f]["frame"].get<int>();  // the take's frame numbers (from 1)
        EXPECT_EQ(number, f == 0 ? 1 : 3);
        const int k = number - 1;
        double worst = 0;
        for (const auto& p : s["frames"][f]["patches"]) {
            const int corner = p["macro_markers"][p["sub_patch"].get<int>()].get<int>();
            const Eigen::RowVector3d m = in.face.rest.row(corner) * in.R[static_cast<size_t>(k)].transpose() + in.t[static_cast<size_t>(k)];
            const auto& b300 = p["control"][0];
            for (int c = 0; c < 3; ++c) worst = std::max(worst, std::abs(b300[static_cast<size_t>(c)].get<double>() - m[c]));
        }
        EXPECT_LT(worst, 1e-4) << "b300 of each patch is its macro corner marker";  // C3D float positions
    }
}

TEST(DeformCommand, TakeMissingALayoutMarkerIsAClearError) {
    if (!std::filesystem::exists(test::mofrag_binary())) GTEST_SKIP() << "mofrag binary not built";
    const Inputs in = write_inputs(/*drop_marker=*/true);
    const auto r = test::run_command(args(in) + " --out " + (in.dir / "o.pc2").string());
    EXPECT_EQ(r.exit_code, 1);
    EXPECT_NE(r.err.find("take has no marker named " + in.face.layout[3].name), std::string::npos) << r.err;
}

TEST(DeformCommand, UnknownMethodIsAUsageError) {
    if (!std::filesystem::exists(test::mofrag_binary())) GTEST_SKIP() << "mofrag binary not built";
    const Inputs in = write_inputs();
    const auto r = test::run_command(args(in) + " --method spline --out " + (in.dir / "o.pc2").string());
    EXPECT_EQ(r.exit_code, 2);
    EXPECT_NE(r.err.find("--method"), std::string::npos) << r.err;
}

// A mesh in centimetres for millimetre markers: one line that says so, exit 1 (a data error,
// not a usage error), no output.
TEST(DeformCommand, MeshInOtherUnitsIsAClearError) {
    if (!std::filesystem::exists(test::mofrag_binary())) GTEST_SKIP() << "mofrag binary not built";
    const Inputs in = write_inputs();
    Mesh cm = in.face.mesh;
    cm.V *= 0.1;
    const auto mesh_cm = in.dir / "neutral_cm.obj";
    replay::write_obj(mesh_cm, cm);
    const auto out = in.dir / "o.pc2";
    const auto r = test::run_command(test::mofrag_binary().string() + " deform --mesh " + mesh_cm.string() +
                                     " --layout " + in.layout.string() + " --markers " + in.take.string() +
                                     " --out " + out.string());
    EXPECT_EQ(r.exit_code, 1) << r.err;
    EXPECT_NE(r.err.find("the markers are not on the mesh"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("10× too small (in cm?)"), std::string::npos) << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    EXPECT_FALSE(std::filesystem::exists(out));
}

// render checks the take against the face as deform does: the layout binds each marker to the
// vertex nearest its rest position, the mesh is then scaled to centimetres, and the take (mm)
// is not on it: one line, exit 1, nothing written.
TEST(RenderCommand, MarkersNotOnTheMeshAreADataError) {
    if (!std::filesystem::exists(test::mofrag_binary())) GTEST_SKIP() << "mofrag binary not built";
    const Inputs in = write_inputs();
    std::vector<MarkerInfo> bound = in.face.layout.markers();
    for (size_t k = 0; k < bound.size(); ++k) {
        Eigen::Index v = 0;
        (in.face.mesh.V.rowwise() - in.face.rest.row(static_cast<Eigen::Index>(k))).rowwise().squaredNorm().minCoeff(&v);
        bound[k].vertex = static_cast<int>(v);
    }
    const auto layout = in.dir / "bound.json";
    replay::write_layout_json(layout, MarkerLayout(bound));
    Mesh cm = in.face.mesh;
    cm.V *= 0.1;
    const auto mesh_cm = in.dir / "neutral_cm.obj";
    replay::write_obj(mesh_cm, cm);
    const auto out = in.dir / "render_out";
    const auto r = test::run_command(test::mofrag_binary().string() + " render " + in.take.string() + " --mesh " +
                                     mesh_cm.string() + " --layout " + layout.string() + " --out " + out.string() + "/");
    EXPECT_EQ(r.exit_code, 1) << r.err;
    EXPECT_NE(r.err.find("the markers are not on the mesh"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("neutral_cm.obj"), std::string::npos) << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    EXPECT_FALSE(std::filesystem::exists(out / "frame_000000.png"));
}

// --neutral-frame is a frame number as the take stores it: in a take numbered 101..104 whose
// frame 103 is the rest pose, 103 selects it, the mesh comes out at rest there, and the
// summary names it.
TEST(DeformCommand, NeutralFrameIsTheTakesOwnFrameNumber) {
    if (!std::filesystem::exists(test::mofrag_binary())) GTEST_SKIP() << "mofrag binary not built";
    const Inputs in = write_inputs(false, 101, 2);
    const auto out = in.dir / "out.pc2";
    const auto r = test::run_command(args(in) + " --neutral-frame 103 --out " + out.string() + " --json");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_EQ(nlohmann::json::parse(r.out)["neutral_frame"], 103);
    const auto frames = replay::read_pc2(out);
    ASSERT_EQ(frames.size(), 4u);
    EXPECT_LT((frames[2] - in.face.mesh.V).cwiseAbs().maxCoeff(), 1e-3);
    for (size_t k = 0; k < frames.size(); ++k) {
        const Eigen::MatrixX3d expect = (in.face.mesh.V * in.R[k].transpose()).rowwise() + in.t[k];
        EXPECT_LT((frames[k] - expect).cwiseAbs().maxCoeff(), 1e-3) << "frame " << 101 + k;
    }
    const auto outside = test::run_command(args(in) + " --neutral-frame 2 --out " + out.string());
    EXPECT_EQ(outside.exit_code, 2) << outside.err;
    EXPECT_NE(outside.err.find("--neutral-frame 2 is outside the take (frames 101..104)"), std::string::npos) << outside.err;
}

// --frames A:B deforms exactly those frames (numbers as stored) into the point cache.
TEST(DeformCommand, FramesDeformsOnlyTheRange) {
    if (!std::filesystem::exists(test::mofrag_binary())) GTEST_SKIP() << "mofrag binary not built";
    const Inputs in = write_inputs(false, 101, 1);
    const auto out = in.dir / "cut.pc2";
    const auto r =
        test::run_command(args(in) + " --frames 102:103 --neutral-frame 102 --out " + out.string() + " --json");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_EQ(nlohmann::json::parse(r.out)["frames"], 2);
    replay::Pc2Header h;
    const auto frames = replay::read_pc2(out, &h);
    ASSERT_EQ(frames.size(), 2u);
    EXPECT_EQ(h.start_frame, 102.0f);
    for (size_t k = 0; k < 2; ++k) {
        const Eigen::MatrixX3d expect = (in.face.mesh.V * in.R[k + 1].transpose()).rowwise() + in.t[k + 1];
        EXPECT_LT((frames[k] - expect).cwiseAbs().maxCoeff(), 1e-3) << "frame " << 102 + k;
    }
    const auto bad = test::run_command(args(in) + " --frames 103:120 --out " + out.string());
    EXPECT_EQ(bad.exit_code, 2) << bad.err;
    EXPECT_NE(bad.err.find("--frames 120 is outside the take (frames 101..104)"), std::string::npos) << bad.err;
    // The neutral frame must be one of the frames deformed.
    const auto neutral = test::run_command(args(in) + " --frames 103: --neutral-frame 102 --out " + out.string());
    EXPECT_EQ(neutral.exit_code, 2) << neutral.err;
    EXPECT_NE(neutral.err.find("--neutral-frame 102 is outside the take (frames 103..104)"), std::string::npos)
        << neutral.err;
}
