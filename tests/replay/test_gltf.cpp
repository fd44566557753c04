// glTF 2.0 binary export: the file is read back here from the GLB layout of the Khronos
// specification (header, JSON chunk, BIN chunk, accessors into buffer views), not through
// the writer's code; the truth is the rig and the weights the test made.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstring>
#include <nlohmann/json.hpp>

#include "core/arkit.h"
#include "replay/gltf.h"
#include "replay/live_link_csv.h"
#include "tests/support/test_support.h"

using namespace mofrag;
namespace fs = std::filesystem;

namespace {

struct Glb {
    std::uint32_t magic = 0, version = 0, length = 0;
    nlohmann::json json;
    std::string bin;
    std::size_t file_size = 0, json_chunk_length = 0;

    std::vector<float> floats(int accessor) const {
        const auto& a = json["accessors"][accessor];
        EXPECT_EQ(a["componentType"], 5126);
        const auto& v = json["bufferViews"][a["bufferView"].get<int>()];
        const int comps = a["type"] == "SCALAR" ? 1 : a["type"] == "VEC2" ? 2 : a["type"] == "VEC3" ? 3 : 4;
        const std::size_t n = a["count"].get<std::size_t>() * static_cast<std::size_t>(comps);
        const std::size_t at = v["byteOffset"].get<std::size_t>() + a.value("byteOffset", std::size_t{0});
        EXPECT_LE(at + n * 4, bin.size());
        std::vector<float> out(n);
        std::memcpy(out.data(), bin.data() + at, n * 4);
        return out;
    }
};

std::uint32_t le32(const std::string& s, std::size_t at) {
    std::uint32_t v = 0;
    for (int i = 3; i >= 0; --i) v = (v << 8) | static_cast<unsigned char>(s[at + static_cast<size_t>(i)]);
    return v;
}

Glb read_glb(const fs::path& p) {
    Glb g;
    const std::string s = test::read_file(p);
    g.file_size = s.size();
    if (s.size() < 28) return g;
    g.magic = le32(s, 0);
    g.version = le32(s, 4);
    g.length = le32(s, 8);
    g.json_chunk_length = le32(s, 12);
    EXPECT_EQ(le32(s, 16), 0x4E4F534Au);  // "JSON"
    g.json = nlohmann::json::parse(s.substr(20, g.json_chunk_length));
    const std::size_t b = 20 + g.json_chunk_length;
    const std::uint32_t bin_length = le32(s, b);
    EXPECT_EQ(le32(s, b + 4), 0x004E4942u);  // "BIN\0"
    g.bin = s.substr(b + 8, bin_length);
    return g;
}

void write_obj(const fs::path& p, const Eigen::MatrixX3d& V) {
    std::string s;
    char line[128];
    for (Eigen::Index i = 0; i < V.rows(); ++i) {
        std::snprintf(line, sizeof line, "v %.6f %.6f %.6f\n", V(i, 0), V(i, 1), V(i, 2));
        s += line;
    }
    s += "f 1 2 3\nf 1 3 4\n";
    test::write_file(p, s);
}

// A 25-unit-tall "head" (so its units are judged cm) with three ARKit shapes, one of them
// given per side, and one shape ARKit does not have.
struct Rig {
    fs::path dir;
    Eigen::MatrixX3d neutral, jaw, blink, brow;  // brow: the sum of the two sides' offsets
};

Rig make_rig() {
    Rig r;
    r.dir = test::temp_dir("rig");
    r.neutral.resize(4, 3);
    r.neutral << -8, 0, 0, 8, 0, 0, 8, 25, 2, -8, 25, 2;
    write_obj(r.dir / "generic_neutral_mesh.obj", r.neutral);
    auto shape = [&](const char* name, int v, Eigen::Vector3d d) {
        Eigen::MatrixX3d V = r.neutral;
        V.row(v) += d.transpose();
        write_obj(r.dir / name, V);
        Eigen::MatrixX3d D = Eigen::MatrixX3d::Zero(4, 3);
        D.row(v) = d.transpose();
        return D;
    };
    r.jaw = shape("jawOpen.obj", 0, {0, -1.5, 0.25});
    r.blink = shape("eyeBlink_L.obj", 2, {0, -0.5, 0});
    r.brow = shape("browInnerUp_L.obj", 3, {0.125, 0, 0}) + shape("browInnerUp_R.obj", 2, {0, 0.25, 0});
    shape("cheekRaiser_L.obj", 1, {1, 1, 1});
    return r;
}

std::vector<FaceWeights> make_weights() {
    std::vector<FaceWeights> frames(3);
    for (int i = 0; i < 3; ++i) {
        FaceWeights& w = frames[static_cast<size_t>(i)];
        w.frame = i;
        w.time_s = i / 30.0;
        w.shapes[*arkit_shape_index("JawOpen")] = 0.5f * static_cast<float>(i);
        w.shapes[*arkit_shape_index("EyeBlinkLeft")] = 0.25f * static_cast<float>(i);
        w.shapes[*arkit_shape_index("BrowInnerUp")] = 0.125f * static_cast<float>(i);
        w.shapes[*arkit_shape_index("MouthSmileLeft")] = 0.75f;  // the rig has no such target
    }
    frames[1].head_ypr_rad = {0, 0.2, 0};
    frames[2].head_ypr_rad = {0.6, -0.3, 0};
    return frames;
}

void expect_rows(const std::vector<float>& got, const Eigen::MatrixX3d& want, const char* what) {
    ASSERT_EQ(got.size(), static_cast<size_t>(want.size())) << what;
    for (Eigen::Index i = 0; i < want.rows(); ++i)
        for (int c = 0; c < 3; ++c) EXPECT_NEAR(got[static_cast<size_t>(i) * 3 + static_cast<size_t>(c)], want(i, c), 1e-6) << what << " " << i;
}

}  // namespace

TEST(GltfExport, MorphTargetsWeightsAndHeadRotationReadBack) {
    const Rig rig = make_rig();
    const fs::path dir = test::temp_dir("gltf");
    replay::write_live_link_csv(dir / "w.csv", make_weights(), 30);
    const auto r = test::run_command(test::mofrag_binary().string() + " export-gltf --rig " + rig.dir.string() + " --weights " +
                                     (dir / "w.csv").string() + " --rate 30 --out " + (dir / "f.glb").string());
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_NE(r.out.find("10 mm per unit"), std::string::npos) << r.out;
    const Glb g = read_glb(dir / "f.glb");
    EXPECT_EQ(g.magic, 0x46546C67u);  // "glTF"
    EXPECT_EQ(g.version, 2u);
    EXPECT_EQ(g.length, g.file_size);
    EXPECT_EQ(g.json_chunk_length % 4, 0u);
    for (const auto& v : g.json["bufferViews"]) EXPECT_EQ(v["byteOffset"].get<std::size_t>() % 4, 0u);
    EXPECT_EQ(g.json["asset"]["version"], "2.0");
    EXPECT_EQ(g.json["buffers"][0]["byteLength"].get<std::size_t>(), g.bin.size());

    const auto& mesh = g.json["meshes"][0];
    EXPECT_EQ(mesh["extras"]["targetNames"], (nlohmann::json{"EyeBlinkLeft", "JawOpen", "BrowInnerUp"}));
    const auto& prim = mesh["primitives"][0];
    const int pos = prim["attributes"]["POSITION"];
    EXPECT_EQ(g.json["accessors"][pos]["count"], 4);
    EXPECT_EQ(g.json["accessors"][pos]["min"], (nlohmann::json{-8.0, 0.0, 0.0}));
    EXPECT_EQ(g.json["accessors"][pos]["max"], (nlohmann::json{8.0, 25.0, 2.0}));
    expect_rows(g.floats(pos), rig.neutral, "neutral");
    EXPECT_EQ(g.json["accessors"][prim["indices"].get<int>()]["count"], 6);
    ASSERT_EQ(prim["targets"].size(), 3u);
    expect_rows(g.floats(prim["targets"][0]["POSITION"]), rig.blink, "EyeBlinkLeft");
    expect_rows(g.floats(prim["targets"][1]["POSITION"]), rig.jaw, "JawOpen");
    expect_rows(g.floats(prim["targets"][2]["POSITION"]), rig.brow, "BrowInnerUp");

    const auto& anim = g.json["animations"][0];
    std::map<std::string, nlohmann::json> sampler_of;
    for (const auto& ch : anim["channels"]) {
        EXPECT_EQ(ch["target"]["node"], 0);
        sampler_of[ch["target"]["path"]] = anim["samplers"][ch["sampler"].get<int>()];
    }
    ASSERT_EQ(sampler_of.size(), 3u);
    const std::vector<float> times = g.floats(sampler_of["weights"]["input"]);
    ASSERT_EQ(times.size(), 3u);
    EXPECT_NEAR(times[2], 2 / 30.0, 1e-5);
    const std::vector<float> w = g.floats(sampler_of["weights"]["output"]);
    ASSERT_EQ(w.size(), 9u);  // frames × targets
    EXPECT_NEAR(w[3 + 0], 0.25, 1e-6);   // frame 1: EyeBlinkLeft
    EXPECT_NEAR(w[3 + 1], 0.5, 1e-6);    //          JawOpen
    EXPECT_NEAR(w[3 + 2], 0.125, 1e-6);  //          BrowInnerUp
    const std::vector<float> q = g.floats(sampler_of["rotation"]["output"]);
    ASSERT_EQ(q.size(), 12u);
    // Frame 1: pitch 0.2 about +X alone.
    EXPECT_NEAR(q[4], std::sin(0.1), 1e-6);
    EXPECT_NEAR(q[5], 0, 1e-6);
    EXPECT_NEAR(q[7], std::cos(0.1), 1e-6);
    // Frame 2: yaw 0.6 then pitch -0.3: the face's front (+Z) turns to
    // (cos p sin y, -sin p, cos y cos p).
    const Eigen::Quaterniond q2(q[11], q[8], q[9], q[10]);
    const Eigen::Vector3d front = q2 * Eigen::Vector3d::UnitZ();
    EXPECT_NEAR(front.x(), std::cos(-0.3) * std::sin(0.6), 1e-5);
    EXPECT_NEAR(front.y(), -std::sin(-0.3), 1e-5);
    EXPECT_NEAR(front.z(), std::cos(0.6) * std::cos(-0.3), 1e-5);
}

TEST(GltfExport, HeadTranslationInTheMeshUnits) {
    const Rig rig = make_rig();
    std::vector<FaceWeights> frames = make_weights();
    frames[1].head_translation_mm = {10, -25, 5};
    replay::GltfExportOptions options;
    options.mm_per_unit = 10;  // cm
    const fs::path out = test::temp_dir("gltf") / "t.glb";
    replay::write_glb_animation(out, replay::read_arkit_rig(rig.dir), frames, options);
    const Glb g = read_glb(out);
    const auto& anim = g.json["animations"][0];
    std::vector<float> t;
    for (const auto& ch : anim["channels"])
        if (ch["target"]["path"] == "translation") t = g.floats(anim["samplers"][ch["sampler"].get<int>()]["output"]);
    ASSERT_EQ(t.size(), 9u);
    EXPECT_FLOAT_EQ(t[3], 1.0f);
    EXPECT_FLOAT_EQ(t[4], -2.5f);
    EXPECT_FLOAT_EQ(t[5], 0.5f);
    EXPECT_FLOAT_EQ(t[0], 0.0f);
}

TEST(GltfExport, RigProblemsAreOneLineErrors) {
    const Rig rig = make_rig();
    const fs::path dir = test::temp_dir("gltf");
    replay::write_live_link_csv(dir / "w.csv", make_weights(), 30);
    test::write_file(rig.dir / "jawLeft.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
    const auto r = test::run_command(test::mofrag_binary().string() + " export-gltf --rig " + rig.dir.string() + " --weights " +
                                     (dir / "w.csv").string() + " --out " + (dir / "f.glb").string());
    EXPECT_EQ(r.exit_code, 1);
    EXPECT_NE(r.err.find("jawLeft.obj: has 3 vertices, the neutral generic_neutral_mesh.obj has 4"), std::string::npos) << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    EXPECT_FALSE(fs::exists(dir / "f.glb"));
}
