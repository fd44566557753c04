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

// A binding written by `mofrag bind`, then one numeric field at a time made impossible: each is
// rejected when the binding is read, one line naming the file and the field, exit 1 (with the
// head band cut to 2 markers, a bad scale or rotation otherwise drove the face far off, exit 0).
TEST(CliBind, ABindingWithAnImpossibleNumberIsRejectedWhenRead) {
    if (!fs::exists(test::mofrag_binary())) GTEST_SKIP() << "mofrag binary not built";
    MOFRAG_SHARED_DATA_OR_SKIP(obj, "meshes/ict-facekit/generic_neutral_mesh.obj");
    MOFRAG_SHARED_DATA_OR_SKIP(c3d, "c3d/sample_29__Facial-Sing.c3d");
    const fs::path dir = test::temp_dir("cli_bind_numbers");
    const std::string bin = test::mofrag_binary().string();
    const auto b = test::run_command(bin + " bind --mesh " + q(obj) + " --markers " + q(c3d) + " --out " +
                                     q(dir / "face.binding.json"));
    ASSERT_EQ(b.exit_code, 0) << b.err;
    nlohmann::json good = nlohmann::json::parse(test::read_file(dir / "face.binding.json"));
    ASSERT_GE(good.at("jig").size(), 3u);
    ASSERT_GE(good.at("markers").size(), 4u);
    using nlohmann::json;
    const json zero = json::array({json::array({0, 0, 0}), json::array({0, 0, 0}), json::array({0, 0, 0})});
    const json doubled = json::array({json::array({2, 0, 0}), json::array({0, 2, 0}), json::array({0, 0, 2})});
    const json mirror = json::array({json::array({1, 0, 0}), json::array({0, 1, 0}), json::array({0, 0, -1})});
    struct Bad {
        std::string field;       // what the message must name
        json::json_pointer where;
        json value;
        bool two_band_markers = false;
    };
    const std::vector<Bad> bad = {
        {"\"scale\"", json::json_pointer("/take_to_mesh/scale"), -1, true},
        {"\"scale\"", json::json_pointer("/take_to_mesh/scale"), 0, true},
        {"\"scale\"", json::json_pointer("/take_to_mesh/scale"), 1e300},
        {"\"rotation\"", json::json_pointer("/take_to_mesh/rotation"), zero, true},
        {"\"rotation\"", json::json_pointer("/take_to_mesh/rotation"), doubled},
        {"\"rotation\"", json::json_pointer("/take_to_mesh/rotation"), mirror},
        {"take_to_mesh.rotation", json::json_pointer("/take_to_mesh/rotation/1/2"), 1e300},
        {"take_to_mesh.translation", json::json_pointer("/take_to_mesh/translation/0"), 1e300},
        {"markers[0].head", json::json_pointer("/markers/0/head/1"), 1e300},
        {"markers[2].surface", json::json_pointer("/markers/2/surface/2"), -1e300},
        {"jig[0].rest", json::json_pointer("/jig/0/rest/0"), 1e300},
        {"\"distance_mm\"", json::json_pointer("/markers/1/distance_mm"), -5},
        {"\"vertex\"", json::json_pointer("/markers/1/vertex"), 1e300},
        {"\"mesh_units_mm\"", json::json_pointer("/mesh_units_mm"), 1e300},
        {"\"neutral_frame\"", json::json_pointer("/neutral_frame"), -3},
        {"\"neutral_frame\"", json::json_pointer("/neutral_frame"), 1e300},
        {"\"flag_threshold_mm\"", json::json_pointer("/flag_threshold_mm"), 1e300},
        {"\"version\"", json::json_pointer("/version"), 1.5},
    };
    for (const Bad& k : bad) {
        json j = good;
        while (k.two_band_markers && j["jig"].size() > 2) j["jig"].erase(j["jig"].size() - 1);
        j[k.where] = k.value;
        const fs::path p = dir / "bad.binding.json";
        test::write_file(p, j.dump());
        const std::string what = k.where.to_string() + " = " + k.value.dump();
        const auto d = test::run_command(bin + " deform --binding " + q(p) + " --markers " + q(c3d) + " --out " +
                                         q(dir / "o.pc2"));
        EXPECT_EQ(d.exit_code, 1) << what << ": " << d.err;
        EXPECT_EQ(lines(d.err), 1) << what << ": " << d.err;
        EXPECT_EQ(d.err.rfind("mofrag: " + p.string() + ": ", 0), 0u) << what << ": " << d.err;
        EXPECT_NE(d.err.find(k.field), std::string::npos) << what << ": " << d.err;
        EXPECT_EQ(d.err.find("nan "), std::string::npos) << what << ": " << d.err;  // "-nan mm apart"
    }
    // A head band of one or two markers, or of markers on one line, gives no head pose.
    for (int variant = 0; variant < 3; ++variant) {
        json j = good;
        const size_t keep = variant == 0 ? 2 : variant == 1 ? 1 : j["jig"].size();
        while (j["jig"].size() > keep) j["jig"].erase(j["jig"].size() - 1);
        if (variant == 2)
            for (size_t k = 0; k < j["jig"].size(); ++k) j["jig"][k]["rest"] = json::array({10.0 * static_cast<double>(k), 5.0, 7.0});
        const fs::path p = dir / "band.binding.json";
        test::write_file(p, j.dump());
        const auto d = test::run_command(bin + " deform --binding " + q(p) + " --markers " + q(c3d) + " --out " +
                                         q(dir / "o.pc2"));
        EXPECT_EQ(d.exit_code, 1) << "band variant " << variant << ": " << d.err;
        EXPECT_EQ(lines(d.err), 1) << d.err;
        EXPECT_NE(d.err.find("jig: "), std::string::npos) << d.err;
    }
}

}  // namespace
}  // namespace mofrag
