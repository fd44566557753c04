#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "tests/support/test_support.h"

namespace mofrag {
namespace {

namespace fs = std::filesystem;

std::string q(const fs::path& p) { return "'" + p.string() + "'"; }

int lines(const std::string& s) {
    int n = 0;
    for (char c : s) n += c == '\n';
    return n;
}

// `mofrag bind` on the real facial take, then `mofrag deform --binding` on it, and the
// errors a user meets with a binding.
TEST(CliBind, RealTakeBindsAndDeformsThroughTheBinding) {
    if (!fs::exists(test::mofrag_binary())) GTEST_SKIP() << "mofrag binary not built";
    MOFRAG_SHARED_DATA_OR_SKIP(obj, "meshes/ict-facekit/generic_neutral_mesh.obj");
    MOFRAG_SHARED_DATA_OR_SKIP(c3d, "c3d/sample_29__Facial-Sing.c3d");
    MOFRAG_SHARED_DATA_OR_SKIP(other, "c3d/sample_01__Eb015pr.c3d");
    const fs::path dir = test::temp_dir("cli_bind");
    const std::string bin = test::mofrag_binary().string();
    const auto b = test::run_command(bin + " bind --mesh " + q(obj) + " --markers " + q(c3d) + " --out " +
                                     q(dir / "b.json") + " --preview " + q(dir / "b.png") + " --json");
    ASSERT_EQ(b.exit_code, 0) << b.err;
    const auto j = nlohmann::json::parse(b.out);
    EXPECT_EQ(j.at("mesh_units_mm"), 10);
    EXPECT_EQ(j.at("up_axis"), "y");
    EXPECT_EQ(j.at("jig").size(), 4u);
    EXPECT_NE(b.err.find("bind: fitting"), std::string::npos) << "progress lines on stderr";
    const std::string png = test::read_file(dir / "b.png");
    ASSERT_GT(png.size(), 8u);
    EXPECT_EQ(png.substr(1, 3), "PNG");

    const auto d = test::run_command(bin + " deform --binding " + q(dir / "b.json") + " --markers " + q(c3d) +
                                     " --out " + q(dir / "o.pc2") + " --json");
    ASSERT_EQ(d.exit_code, 0) << d.err;
    EXPECT_EQ(nlohmann::json::parse(d.out).at("frames"), 3000);
    EXPECT_EQ(nlohmann::json::parse(d.out).at("vertices"), 26719);

    // Another take's markers: one line, exit 1.
    const auto e1 = test::run_command(bin + " deform --binding " + q(dir / "b.json") + " --markers " + q(other) +
                                      " --out " + q(dir / "x.pc2"));
    EXPECT_EQ(e1.exit_code, 1) << e1.err;
    EXPECT_EQ(lines(e1.err), 1) << e1.err;
    EXPECT_NE(e1.err.find("has no marker named"), std::string::npos) << e1.err;
    // A mesh as well as the binding: a usage error.
    const auto e2 = test::run_command(bin + " deform --binding " + q(dir / "b.json") + " --mesh " + q(obj) +
                                      " --markers " + q(c3d) + " --out " + q(dir / "x.pc2"));
    EXPECT_EQ(e2.exit_code, 2) << e2.err;
    // The binding's mesh is gone: one line naming it, exit 1.
    auto moved = nlohmann::json::parse(test::read_file(dir / "b.json"));
    moved["mesh"] = "nowhere/face.obj";
    test::write_file(dir / "moved.json", moved.dump());
    const auto e3 = test::run_command(bin + " render " + q(c3d) + " --binding " + q(dir / "moved.json") + " --out " +
                                      q(dir / "x.mp4"));
    EXPECT_EQ(e3.exit_code, 1) << e3.err;
    EXPECT_EQ(lines(e3.err), 1) << e3.err;
    EXPECT_NE(e3.err.find("nowhere/face.obj"), std::string::npos) << e3.err;
}

// Outputs that cannot be written fail at once, before the fit, and a preview that cannot be
// written leaves no binding behind.
TEST(CliBind, UnwritableOutputsFailBeforeTheFitAndLeaveNothing) {
    if (!fs::exists(test::mofrag_binary())) GTEST_SKIP() << "mofrag binary not built";
    MOFRAG_SHARED_DATA_OR_SKIP(obj, "meshes/ict-facekit/generic_neutral_mesh.obj");
    MOFRAG_SHARED_DATA_OR_SKIP(c3d, "c3d/sample_29__Facial-Sing.c3d");
    const fs::path dir = test::temp_dir("cli_bind_out");
    const std::string bin = test::mofrag_binary().string();
    const std::string in = " bind --mesh " + q(obj) + " --markers " + q(c3d);
    const auto e1 = test::run_command(bin + in + " --out " + q(dir / "missing" / "b.json"));
    EXPECT_EQ(e1.exit_code, 1) << e1.err;
    EXPECT_EQ(lines(e1.err), 1) << e1.err;
    EXPECT_NE(e1.err.find("does not exist"), std::string::npos) << e1.err;
    EXPECT_EQ(e1.err.find("bind: reading"), std::string::npos) << "failed after reading: " << e1.err;
    const auto e2 = test::run_command(bin + in + " --out " + q(dir / "b.json") + " --preview " + q(dir / "missing" / "p.png"));
    EXPECT_EQ(e2.exit_code, 1) << e2.err;
    EXPECT_EQ(lines(e2.err), 1) << e2.err;
    EXPECT_FALSE(fs::exists(dir / "b.json"));
    const auto e3 = test::run_command(bin + in + " --out " + q(dir));
    EXPECT_EQ(e3.exit_code, 1) << e3.err;
    EXPECT_NE(e3.err.find("is a folder"), std::string::npos) << e3.err;
}

}  // namespace
}  // namespace mofrag
