// OBJ, PC2 and layout JSON: readers, writers, round trips and bad input.
#include <gtest/gtest.h>

#include <array>
#include <cstring>
#include <fstream>
#include <random>
#include <sstream>

#include "core/error.h"
#include "replay/layout_json.h"
#include "replay/obj.h"
#include "replay/pc2.h"
#include "tests/support/test_support.h"

using namespace mofrag;
using namespace mofrag::replay;
namespace fs = std::filesystem;

namespace {

using mofrag::test::read_file;
using mofrag::test::write_file;


// An independent reading of an OBJ's `v` and `vt` lines and face corner indices (1-based
// `v/vt` pairs), used as ground truth for the reader.
struct PlainObj {
    std::vector<std::array<double, 3>> v;
    std::vector<std::array<double, 2>> vt;
    std::vector<std::vector<std::pair<int, int>>> faces;
};

PlainObj plain_obj(const fs::path& p) {
    PlainObj o;
    std::ifstream in(p);
    std::string line;
    while (std::getline(in, line)) {
        std::istringstream ls(line);
        std::string tag;
        ls >> tag;
        if (tag == "v") {
            std::array<double, 3> x{};
            ls >> x[0] >> x[1] >> x[2];
            o.v.push_back(x);
        } else if (tag == "vt") {
            std::array<double, 2> x{};
            ls >> x[0] >> x[1];
            o.vt.push_back(x);
        } else if (tag == "f") {
            std::vector<std::pair<int, int>> f;
            std::string c;
            while (ls >> c) {
                const auto slash = c.find('/');
                const int vi = std::stoi(c.substr(0, slash));
                const int ti = slash == std::string::npos ? 0 : std::stoi(c.substr(slash + 1));
                f.emplace_back(vi, ti);
            }
            o.faces.push_back(f);
        }
    }
    return o;
}

template <typename F>
std::string error_of(F&& f) {
    try {
        f();
    } catch (const Error& e) {
        return e.what();
    }
    return "(no error)";
}

}  // namespace

// ---------------------------------------------------------------------------------------- OBJ

TEST(FormatsObj, IctFaceKitNeutral) {
    MOFRAG_SHARED_DATA_OR_SKIP(path, "meshes/ict-facekit/generic_neutral_mesh.obj");
    const Mesh mesh = read_obj(path);
    // README: 26,719 vertices; 25,836 quads + 548 triangles -> 548 + 2 * 25,836 triangles.
    EXPECT_EQ(mesh.vertex_count(), 26719);
    EXPECT_EQ(mesh.face_count(), 548 + 2 * 25836);
    EXPECT_EQ(mesh_problem(mesh), "");
    // 28,911 texture coordinates for 26,719 vertices: seams, so no single UV per vertex.
    EXPECT_EQ(mesh.UV.rows(), 0);
    EXPECT_EQ(mesh.N.rows(), 0);  // the file has no normals

    const PlainObj plain = plain_obj(path);
    ASSERT_EQ(plain.v.size(), 26719u);
    for (size_t i = 0; i < plain.v.size(); ++i)
        for (int d = 0; d < 3; ++d)
            ASSERT_NEAR(mesh.V(static_cast<int>(i), d), plain.v[i][static_cast<size_t>(d)], 1e-9) << i;
    // Fan triangulation in corner order: face k with n corners gives n - 2 triangles (c0, ci, ci+1).
    int row = 0;
    for (const auto& f : plain.faces)
        for (size_t c = 1; c + 1 < f.size(); ++c, ++row) {
            ASSERT_EQ(mesh.F(row, 0), f[0].first - 1);
            ASSERT_EQ(mesh.F(row, 1), f[c].first - 1);
            ASSERT_EQ(mesh.F(row, 2), f[c + 1].first - 1);
        }
    EXPECT_EQ(row, mesh.face_count());
}

// `usemtl` names a face group even when no .mtl file is there (the ICT FaceKit has only
// materials: M_Face, M_Teeth, ...); with `g` as well, a face's group is "group/material".
TEST(FormatsObj, MaterialsNameFaceGroups) {
    const fs::path dir = test::temp_dir("obj_usemtl");
    write_file(dir / "mtl.obj",
               "mtllib missing.mtl\n"
               "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 2 0 0\n"
               "usemtl M_Face\nf 1 2 3\nf 1 3 4\n"
               "usemtl M_Teeth\nf 2 5 3\n"
               "usemtl M_Face\nf 4 3 5\n");
    const Mesh m = read_obj(dir / "mtl.obj");
    EXPECT_EQ(m.group_names, (std::vector<std::string>{"M_Face", "M_Teeth"}));
    ASSERT_EQ(m.face_group.size(), 4);
    const int groups[4] = {0, 0, 1, 0};
    for (int f = 0; f < 4; ++f) EXPECT_EQ(m.face_group[f], groups[f]) << f;

    write_file(dir / "both.obj",
               "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n"
               "g head\nf 1 2 3 4\nusemtl skin\nf 1 2 3\n"
               "g eyes\nusemtl sclera\nf 2 3 4\n");
    const Mesh b = read_obj(dir / "both.obj");
    EXPECT_EQ(b.group_names, (std::vector<std::string>{"head", "head/skin", "eyes/sclera"}));
    ASSERT_EQ(b.face_group.size(), 4);
    const int bgroups[4] = {0, 0, 1, 2};
    for (int f = 0; f < 4; ++f) EXPECT_EQ(b.face_group[f], bgroups[f]) << f;
}

// A material's diffuse colour comes from its .mtl (`Kd`, beside the OBJ, every `mtllib` file):
// per face group, in group order; none where the material has no Kd, where Kd only tints a
// diffuse texture (`map_Kd`) or where no .mtl defines the material; no colours at all (and no
// error) when the .mtl is missing.
TEST(FormatsObj, MaterialsTakeTheirDiffuseColourFromTheMtl) {
    const fs::path dir = test::temp_dir("obj_mtl");
    write_file(dir / "eye.mtl",
               "# two eye parts and a textured skin\n"
               "newmtl M_Sclera\nKa 0 0 0\nKd 0.9 0.88 0.85\n"
               "newmtl M_Iris\nNs 10\nKd 0.1 0.3 0.7\n"
               "newmtl M_Skin\nKd 1 1 1\nmap_Kd skin.png\n");
    write_file(dir / "pupil.mtl", "newmtl M_Pupil\nKd 0 0 0\nnewmtl M_Plain\nNs 5\n");
    const std::string body = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 2 0 0\n"
                             "usemtl M_Skin\nf 1 2 3\nusemtl M_Sclera\nf 1 3 4\nusemtl M_Iris\nf 2 5 3\n"
                             "usemtl M_Pupil\nf 4 3 5\nusemtl M_Plain\nf 1 2 4\nusemtl M_Unknown\nf 2 3 4\n";
    write_file(dir / "eye.obj", "mtllib eye.mtl pupil.mtl\n" + body);
    const Mesh m = read_obj(dir / "eye.obj");
    ASSERT_EQ(m.group_names,
              (std::vector<std::string>{"M_Skin", "M_Sclera", "M_Iris", "M_Pupil", "M_Plain", "M_Unknown"}));
    ASSERT_EQ(m.group_diffuse.size(), 6u);
    EXPECT_FALSE(m.group_diffuse[0]);  // a texture's tint
    ASSERT_TRUE(m.group_diffuse[1]);
    EXPECT_EQ(*m.group_diffuse[1], (std::array<float, 3>{0.9f, 0.88f, 0.85f}));
    ASSERT_TRUE(m.group_diffuse[2]);
    EXPECT_EQ(*m.group_diffuse[2], (std::array<float, 3>{0.1f, 0.3f, 0.7f}));
    ASSERT_TRUE(m.group_diffuse[3]);  // black is a colour
    EXPECT_EQ(*m.group_diffuse[3], (std::array<float, 3>{0, 0, 0}));
    EXPECT_FALSE(m.group_diffuse[4]);  // no Kd
    EXPECT_FALSE(m.group_diffuse[5]);  // in no .mtl
    EXPECT_EQ(m.face_count(), 6);

    write_file(dir / "lost.obj", "mtllib lost.mtl\n" + body);
    ObjReadOptions strict;
    strict.strict = true;
    const Mesh lost = read_obj(dir / "lost.obj", strict);
    EXPECT_EQ(lost.group_names, m.group_names);
    EXPECT_TRUE(lost.group_diffuse.empty());
    EXPECT_EQ(lost.F, m.F);
}

TEST(FormatsObj, IctFaceKitMaterialsAreFaceGroups) {
    MOFRAG_SHARED_DATA_OR_SKIP(path, "meshes/ict-facekit/generic_neutral_mesh.obj");
    const Mesh mesh = read_obj(path);
    // The file's `usemtl` lines, in order (grep '^usemtl').
    EXPECT_EQ(mesh.group_names,
              (std::vector<std::string>{"M_Face", "M_BackHead", "M_GumsTongue", "M_Teeth", "M_ScleraLeft", "M_IrisLeft",
                                        "M_ScleraRight", "M_IrisRight", "M_LacrimalFluid", "M_EyeBlend",
                                        "M_EyeOcclusion", "M_EyeLashes"}));
    ASSERT_EQ(mesh.face_group.size(), mesh.face_count());
    // Group of each triangle from the file itself: the last `usemtl` before its `f` line.
    std::ifstream in(path);
    std::string line, material;
    int row = 0;
    while (std::getline(in, line)) {
        std::istringstream ls(line);
        std::string tag;
        ls >> tag;
        if (tag == "usemtl") ls >> material;
        if (tag != "f") continue;
        int corners = 0;
        for (std::string c; ls >> c;) ++corners;
        for (int t = 0; t + 2 < corners; ++t, ++row)
            ASSERT_EQ(mesh.group_names[static_cast<size_t>(mesh.face_group[row])], material) << row;
    }
    EXPECT_EQ(row, mesh.face_count());
}

TEST(FormatsObj, IctQuadsRejectedWithoutTriangulation) {
    MOFRAG_SHARED_DATA_OR_SKIP(path, "meshes/ict-facekit/generic_neutral_mesh.obj");
    ObjReadOptions o;
    o.triangulate = false;
    const std::string what = error_of([&] { read_obj(path, o); });
    EXPECT_NE(what.find("generic_neutral_mesh.obj"), std::string::npos) << what;
    EXPECT_NE(what.find("triangulation is off"), std::string::npos) << what;
}

TEST(FormatsObj, MediaPipeCanonicalFace) {
    MOFRAG_SHARED_DATA_OR_SKIP(path, "meshes/mediapipe/canonical_face_model.obj");
    ObjReadOptions o;
    o.triangulate = false;  // all triangles: must read either way
    const Mesh mesh = read_obj(path, o);
    EXPECT_EQ(mesh.vertex_count(), 468);
    EXPECT_EQ(mesh.face_count(), 898);
    const PlainObj plain = plain_obj(path);
    // One vt per vertex use: per-vertex UVs are well defined and equal the referenced vt.
    ASSERT_EQ(mesh.UV.rows(), 468);
    for (const auto& f : plain.faces)
        for (const auto& [vi, ti] : f) {
            ASSERT_DOUBLE_EQ(mesh.UV(vi - 1, 0), plain.vt[static_cast<size_t>(ti - 1)][0]);
            ASSERT_DOUBLE_EQ(mesh.UV(vi - 1, 1), plain.vt[static_cast<size_t>(ti - 1)][1]);
        }
    for (int i = 0; i < 468; ++i)
        for (int d = 0; d < 3; ++d) ASSERT_NEAR(mesh.V(i, d), plain.v[static_cast<size_t>(i)][static_cast<size_t>(d)], 1e-9);
}

TEST(FormatsObj, RoundTripKeepsEverything) {
    MOFRAG_SHARED_DATA_OR_SKIP(path, "meshes/mediapipe/canonical_face_model.obj");
    Mesh a = read_obj(path);
    a.N = vertex_normals(a.V, a.F);
    a.group_names = {"left", "right"};
    a.face_group.resize(a.face_count());
    for (int f = 0; f < a.face_count(); ++f) a.face_group[f] = f < 400 ? 0 : 1;
    const fs::path out = test::temp_dir("obj") / "face.obj";
    write_obj(out, a);
    const Mesh b = read_obj(out);
    ASSERT_EQ(b.vertex_count(), a.vertex_count());
    EXPECT_TRUE((b.F.array() == a.F.array()).all());
    EXPECT_LT((b.V - a.V).cwiseAbs().maxCoeff(), 1e-12);
    ASSERT_EQ(b.UV.rows(), a.UV.rows());
    EXPECT_LT((b.UV - a.UV).cwiseAbs().maxCoeff(), 1e-12);
    ASSERT_EQ(b.N.rows(), a.N.rows());
    EXPECT_LT((b.N - a.N).cwiseAbs().maxCoeff(), 1e-12);
    EXPECT_EQ(b.group_names, a.group_names);
    EXPECT_TRUE((b.face_group.array() == a.face_group.array()).all());
}

TEST(FormatsObj, FanTriangulationGroupsAndNegativeIndices) {
    const fs::path p = test::temp_dir("obj") / "poly.obj";
    write_file(p,
               "# a quad, a pentagon and a relative-index triangle\n"
               "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 2 0 0\nv 2 1 0\nv 3 0.5 0\n"
               "g front\nf 1 2 3 4\n"
               "g back\nf 2 5 7 6 3\n"
               "g front\nf -3 -2 -1\n");
    const Mesh m = read_obj(p);
    ASSERT_EQ(m.face_count(), 2 + 3 + 1);
    const int expect[6][3] = {{0, 1, 2}, {0, 2, 3}, {1, 4, 6}, {1, 6, 5}, {1, 5, 2}, {4, 5, 6}};
    for (int f = 0; f < 6; ++f)
        for (int c = 0; c < 3; ++c) EXPECT_EQ(m.F(f, c), expect[f][c]) << f;
    EXPECT_EQ(m.group_names, (std::vector<std::string>{"front", "back"}));
    ASSERT_EQ(m.face_group.size(), 6);
    const int groups[6] = {0, 0, 1, 1, 1, 0};
    for (int f = 0; f < 6; ++f) EXPECT_EQ(m.face_group[f], groups[f]);
    ObjReadOptions o;
    o.triangulate = false;
    EXPECT_THROW(read_obj(p, o), FormatError);
}

TEST(FormatsObj, PerVertexNormalsOnlyWhenConsistent) {
    const fs::path dir = test::temp_dir("obj");
    write_file(dir / "ok.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 1\nf 1//1 2//1 3//1\n");
    const Mesh ok = read_obj(dir / "ok.obj");
    ASSERT_EQ(ok.N.rows(), 3);
    EXPECT_EQ(ok.N.row(2), Eigen::RowVector3d(0, 0, 1));
    // Vertex 1 has two different normals in two faces: not a per-vertex attribute.
    write_file(dir / "split.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nvn 0 0 1\nvn 1 0 0\n"
                                  "f 1//1 2//1 3//1\nf 2//2 4//2 3//2\n");
    EXPECT_EQ(read_obj(dir / "split.obj").N.rows(), 0);
}

TEST(FormatsObj, BadFilesGiveFormatErrorsWithThePath) {
    const fs::path dir = test::temp_dir("obj");
    write_file(dir / "range.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n");
    std::string what = error_of([&] { read_obj(dir / "range.obj"); });
    EXPECT_NE(what.find("range.obj"), std::string::npos) << what;
    EXPECT_NE(what.find("vertex"), std::string::npos) << what;

    write_file(dir / "empty.obj", "");
    EXPECT_THROW(read_obj(dir / "empty.obj"), FormatError);

    std::mt19937 rng(7);
    std::string garbage(4096, '\0');
    for (auto& c : garbage) c = static_cast<char>(rng() & 0xFF);
    write_file(dir / "garbage.obj", garbage);
    what = error_of([&] { read_obj(dir / "garbage.obj"); });
    EXPECT_NE(what.find("garbage.obj"), std::string::npos) << what;

    EXPECT_THROW(read_obj(dir / "missing.obj"), IoError);
}

// ---------------------------------------------------------------------------------------- PC2

namespace {

std::vector<Eigen::MatrixX3d> generated_frames(int points, int samples) {
    std::vector<Eigen::MatrixX3d> out;
    for (int s = 0; s < samples; ++s) {
        Eigen::MatrixX3d V(points, 3);
        for (int i = 0; i < points; ++i) V.row(i) << i * 0.5 + s, -i * 0.25, std::sin(i + 0.1 * s) * 100;
        out.push_back(V);
    }
    return out;
}

}  // namespace

TEST(FormatsPc2, RoundTripAndByteLayout) {
    const fs::path p = test::temp_dir("pc2") / "cache.pc2";
    const auto frames = generated_frames(7, 5);
    {
        Pc2Writer w(p, 7, 10.0f, 0.5f);
        for (const auto& V : frames) w.write(V);
        EXPECT_EQ(w.samples(), 5);
    }
    // The layout as specified: 12-byte signature, version, points, start, rate, samples, data.
    const std::string bytes = read_file(p);
    ASSERT_EQ(bytes.size(), 32u + 5u * 7u * 12u);
    EXPECT_EQ(std::memcmp(bytes.data(), "POINTCACHE2\0", 12), 0);
    std::int32_t i32;
    float f32;
    std::memcpy(&i32, bytes.data() + 12, 4);
    EXPECT_EQ(i32, 1);
    std::memcpy(&i32, bytes.data() + 16, 4);
    EXPECT_EQ(i32, 7);
    std::memcpy(&f32, bytes.data() + 20, 4);
    EXPECT_EQ(f32, 10.0f);
    std::memcpy(&f32, bytes.data() + 24, 4);
    EXPECT_EQ(f32, 0.5f);
    std::memcpy(&i32, bytes.data() + 28, 4);
    EXPECT_EQ(i32, 5);
    // Sample 2, point 3, z: offset 32 + (2 * 7 + 3) * 12 + 8.
    std::memcpy(&f32, bytes.data() + 32 + (2 * 7 + 3) * 12 + 8, 4);
    EXPECT_EQ(f32, static_cast<float>(frames[2](3, 2)));

    Pc2Header h;
    const auto back = read_pc2(p, &h);
    EXPECT_EQ(h.points, 7);
    EXPECT_EQ(h.samples, 5);
    EXPECT_EQ(h.start_frame, 10.0f);
    EXPECT_EQ(h.sample_rate, 0.5f);
    ASSERT_EQ(back.size(), 5u);
    for (size_t s = 0; s < 5; ++s)
        for (int i = 0; i < 7; ++i)
            for (int d = 0; d < 3; ++d) EXPECT_EQ(back[s](i, d), static_cast<double>(static_cast<float>(frames[s](i, d))));
}

TEST(FormatsPc2, FileIsValidAfterEveryWrite) {
    const fs::path p = test::temp_dir("pc2") / "stream.pc2";
    const auto frames = generated_frames(4, 6);
    Pc2Writer w(p, 4);
    EXPECT_EQ(read_pc2(p).size(), 0u);  // header only: a valid, empty cache
    for (size_t s = 0; s < frames.size(); ++s) {
        w.write(frames[s]);
        // As if the process were killed now: another reader sees every completed frame.
        const auto now = read_pc2(p);
        ASSERT_EQ(now.size(), s + 1);
        EXPECT_LT((now.back() - frames[s]).cwiseAbs().maxCoeff(), 1e-4);
    }
    EXPECT_THROW(w.write(Eigen::MatrixX3d::Zero(3, 3)), Error);
    w.close();
    EXPECT_THROW(w.write(frames[0]), Error);
}

TEST(FormatsPc2, TruncatedAndBadFiles) {
    const fs::path dir = test::temp_dir("pc2");
    {
        Pc2Writer w(dir / "full.pc2", 100);
        for (const auto& V : generated_frames(100, 3)) w.write(V);
    }
    const std::string full = read_file(dir / "full.pc2");
    write_file(dir / "cut.pc2", full.substr(0, full.size() - 5));
    std::string what = error_of([&] { read_pc2(dir / "cut.pc2"); });
    EXPECT_NE(what.find("cut.pc2"), std::string::npos) << what;
    EXPECT_NE(what.find("3 samples of 100 points"), std::string::npos) << what;

    write_file(dir / "short.pc2", full.substr(0, 20));
    EXPECT_THROW(read_pc2(dir / "short.pc2"), FormatError);
    write_file(dir / "empty.pc2", "");
    EXPECT_THROW(read_pc2(dir / "empty.pc2"), FormatError);

    std::string bad = full;
    bad[0] = 'X';
    write_file(dir / "magic.pc2", bad);
    EXPECT_THROW(read_pc2(dir / "magic.pc2"), FormatError);

    // A header claiming 2^31-1 samples of 2^31-1 points must fail on the size check, not allocate.
    std::string huge = full.substr(0, 32);
    const std::int32_t big = 0x7fffffff;
    std::memcpy(huge.data() + 16, &big, 4);
    std::memcpy(huge.data() + 28, &big, 4);
    write_file(dir / "huge.pc2", huge);
    EXPECT_THROW(read_pc2(dir / "huge.pc2"), FormatError);

    std::string negative = full;
    const std::int32_t minus = -1;
    std::memcpy(negative.data() + 28, &minus, 4);
    write_file(dir / "negative.pc2", negative);
    EXPECT_THROW(read_pc2(dir / "negative.pc2"), FormatError);

    EXPECT_THROW(read_pc2(dir / "missing.pc2"), IoError);
}

// -------------------------------------------------------------------------------- layout JSON

TEST(FormatsLayoutJson, ReadsTheDocumentedForm) {
    const fs::path p = test::temp_dir("layout") / "layout.json";
    write_file(p, R"({"markers":[
        {"name":"FH1","group":"forehead","vertex":12},
        {"name":"LU1","group":"lip_upper"},
        {"name":"LL1","group":"lip_lower","vertex":0},
        {"name":"X"}],
      "triangles":[[0,1,2],[1,2,3]]})");
    const MarkerLayout l = read_layout_json(p);
    ASSERT_EQ(l.size(), 4);
    EXPECT_EQ(l[0].name, "FH1");
    EXPECT_EQ(l[0].group, MarkerGroup::Forehead);
    EXPECT_EQ(l[0].vertex, 12);
    EXPECT_EQ(l[1].group, MarkerGroup::LipUpper);
    EXPECT_FALSE(l[1].vertex.has_value());
    EXPECT_EQ(l[2].vertex, 0);
    EXPECT_EQ(l[3].group, MarkerGroup::Other);
    ASSERT_EQ(l.triangles.rows(), 2);
    EXPECT_EQ(l.triangles.row(1), Eigen::RowVector3i(1, 2, 3));
}

TEST(FormatsLayoutJson, RoundTrip) {
    MarkerLayout a;
    a.add({"J1", MarkerGroup::Jig, std::nullopt});
    a.add({"CH_L", MarkerGroup::Cheek, 4711});
    a.add({"CHIN", MarkerGroup::Chin, 3});
    a.triangles.resize(1, 3);
    a.triangles << 0, 1, 2;
    const fs::path p = test::temp_dir("layout") / "rt.json";
    write_layout_json(p, a);
    const MarkerLayout b = read_layout_json(p);
    ASSERT_EQ(b.size(), a.size());
    for (int i = 0; i < a.size(); ++i) {
        EXPECT_EQ(b[i].name, a[i].name);
        EXPECT_EQ(b[i].group, a[i].group);
        EXPECT_EQ(b[i].vertex, a[i].vertex);
    }
    EXPECT_EQ(b.triangles, a.triangles);
}

TEST(FormatsLayoutJson, BadLayoutsNameTheProblem) {
    const fs::path dir = test::temp_dir("layout");
    auto check = [&](const std::string& file, const std::string& text, const std::string& needle) {
        write_file(dir / file, text);
        const std::string what = error_of([&] { read_layout_json(dir / file); });
        EXPECT_NE(what.find(file), std::string::npos) << what;
        EXPECT_NE(what.find(needle), std::string::npos) << what;
    };
    check("group.json", R"({"markers":[{"name":"A","group":"eyebrow"}]})", "unknown group \"eyebrow\"");
    check("dup.json", R"({"markers":[{"name":"A"},{"name":"A"}]})", "duplicate marker name \"A\"");
    check("tri.json", R"({"markers":[{"name":"A"},{"name":"B"},{"name":"C"}],"triangles":[[0,1,3]]})",
          "refers to marker 3 of 3");
    check("syntax.json", R"({"markers":[{"name":"A"})", "not valid JSON");
    check("huge.json", R"({"markers":[{"name":"A","vertex":1e999}]})", "not valid JSON");
    check("shape.json", R"([1,2,3])", "markers");
    check("noname.json", R"({"markers":[{"group":"jaw"}]})", "name");
    check("vertex.json", R"({"markers":[{"name":"A","vertex":-4}]})", "vertex");
    EXPECT_THROW(read_layout_json(dir / "missing.json"), IoError);
}

TEST(FormatsObj, BadCoordinatesAndShortFacesByLine) {
    const auto dir = mofrag::test::temp_dir("obj_strict");
    const std::string text =
        "# test\n"            // 1
        "v 0 0 0\n"           // 2
        "v 1 nan 0\n"         // 3: NaN
        "v 0 1\n"             // 4: two coordinates
        "v 1 1 abc\n"         // 5: not a number
        "v 2 2 2\n"           // 6
        "f 1 2 3\n"           // 7
        "f 1 2\n"             // 8: two corners
        "f 1 3 4 5\n";        // 9
    write_file(dir / "bad.obj", text);
    std::vector<std::string> warnings;
    ObjReadOptions lenient;
    lenient.warn = [&](const std::string& w) { warnings.push_back(w); };
    const Mesh m = read_obj(dir / "bad.obj", lenient);
    EXPECT_EQ(m.vertex_count(), 5);
    EXPECT_EQ(m.face_count(), 3);  // the 2-corner face is dropped, the quad fanned
    ASSERT_EQ(warnings.size(), 4u) << ::testing::PrintToString(warnings);
    EXPECT_NE(warnings[0].find("line 3:"), std::string::npos) << warnings[0];
    EXPECT_NE(warnings[1].find("line 4:"), std::string::npos) << warnings[1];
    EXPECT_NE(warnings[2].find("line 5:"), std::string::npos) << warnings[2];
    EXPECT_NE(warnings[3].find("line 8:"), std::string::npos) << warnings[3];
    for (const auto& w : warnings) EXPECT_NE(w.find("bad.obj"), std::string::npos) << w;

    ObjReadOptions strict;
    strict.strict = true;
    try {
        (void)read_obj(dir / "bad.obj", strict);
        ADD_FAILURE() << "strict read accepted a NaN coordinate";
    } catch (const FormatError& e) {
        EXPECT_NE(std::string(e.what()).find("line 3:"), std::string::npos) << e.what();
    }
    for (const char* one : {"v 0 0 0\nv 1 0 0\nv 0 1\nf 1 2 3\n", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2\nf 1 2 3\n",
                            "v 0 0 0\nv 1 0 0\nv 0 1 inf\nf 1 2 3\n"}) {
        write_file(dir / "one.obj", one);
        EXPECT_THROW((void)read_obj(dir / "one.obj", strict), FormatError) << one;
    }
    // A clean file gives no warning in either mode.
    write_file(dir / "good.obj", "v 0 0 0\nv 1 0 0 1\nv +0 1e0 -0.5\nvt 0 0\nf 1 2 3\n");
    warnings.clear();
    EXPECT_EQ(read_obj(dir / "good.obj", lenient).face_count(), 1);
    EXPECT_EQ(read_obj(dir / "good.obj", strict).face_count(), 1);
    EXPECT_TRUE(warnings.empty()) << ::testing::PrintToString(warnings);
}

TEST(FormatsObj, FolderIsNotAFile) {
    const auto dir = mofrag::test::temp_dir("obj_folder");
    fs::create_directories(dir / "mesh.obj");
    try {
        (void)read_obj(dir / "mesh.obj");
        ADD_FAILURE() << "a folder read as an OBJ";
    } catch (const IoError& e) {
        EXPECT_NE(std::string(e.what()).find("is a folder, expected a file"), std::string::npos) << e.what();
    }
    fs::create_directories(dir / "layout.json");
    EXPECT_THROW((void)read_layout_json(dir / "layout.json"), IoError);
}

TEST(FormatsLayoutJson, ValidateLayoutNamesTheMarkerOutOfRange) {
    Mesh mesh;
    mesh.V = Eigen::MatrixXd::Zero(4, 3);
    MarkerLayout layout;
    layout.add({"nose", MarkerGroup::Nose, 3});
    layout.add({"free", MarkerGroup::Other, std::nullopt});
    EXPECT_NO_THROW(validate_layout(layout, mesh, "layout.json"));
    layout.add({"chin", MarkerGroup::Chin, 4});
    try {
        validate_layout(layout, mesh, "layout.json");
        ADD_FAILURE() << "vertex 4 of 4 accepted";
    } catch (const FormatError& e) {
        const std::string w = e.what();
        EXPECT_NE(w.find("chin"), std::string::npos) << w;
        EXPECT_NE(w.find("layout.json"), std::string::npos) << w;
        EXPECT_NE(w.find("4"), std::string::npos) << w;
    }
}
