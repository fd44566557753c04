#include <gtest/gtest.h>

#include "core/error.h"
#include "replay/layout_json.h"
#include "replay/obj.h"
#include "sim/face_rig.h"
#include "tests/support/test_support.h"

using namespace mofrag;
using namespace mofrag::sim;
namespace fs = std::filesystem;

namespace {

// A small closed mesh (octahedron), scaled by s, shifted by (dx, 0, 0).
Mesh octahedron(double s = 100, double dx = 0) {
    Mesh m;
    m.V.resize(6, 3);
    m.V << 1, 0, 0, -1, 0, 0, 0, 1, 0, 0, -1, 0, 0, 0, 1, 0, 0, -1;
    m.V *= s;
    m.V.col(0).array() += dx;
    m.F.resize(8, 3);
    m.F << 0, 2, 4, 2, 1, 4, 1, 3, 4, 3, 0, 4, 2, 0, 5, 1, 2, 5, 3, 1, 5, 0, 3, 5;
    return m;
}

// The ICT FaceKit rig, loaded once for the tests that use it.
const FaceRig& ict(const fs::path& dir) {
    static const FaceRig r = load_rig(dir);
    return r;
}

}  // namespace

TEST(RigFiles, TopologyMismatchNamesTheFile) {
    const fs::path dir = test::temp_dir("rig_topology");
    replay::write_obj(dir / "neutral.obj", octahedron());
    replay::write_obj(dir / "jawOpen.obj", octahedron(100, 3));
    Mesh other = octahedron();
    other.F.row(0) << 0, 4, 2;  // same vertices, different face list
    replay::write_obj(dir / "mouthPucker.obj", other);
    try {
        load_rig(dir);
        FAIL() << "no error";
    } catch (const FormatError& e) {
        const std::string m = e.what();
        EXPECT_NE(m.find("mouthPucker.obj"), std::string::npos) << m;
        EXPECT_NE(m.find("topology"), std::string::npos) << m;
    }
    Mesh fewer;
    fewer.V = octahedron().V.topRows(5);
    fewer.F = octahedron().F.topRows(3);
    replay::write_obj(dir / "mouthPucker.obj", fewer);
    try {
        load_rig(dir);
        FAIL() << "no error";
    } catch (const FormatError& e) {
        EXPECT_NE(std::string(e.what()).find("5 vertices"), std::string::npos) << e.what();
    }
}

TEST(RigFiles, MissingFolderOrNeutralIsAnIoError) {
    EXPECT_THROW(load_rig("/nonexistent/rig/folder"), IoError);
    const fs::path dir = test::temp_dir("rig_empty");
    replay::write_obj(dir / "jawOpen.obj", octahedron());
    EXPECT_THROW(load_rig(dir), IoError);
}

TEST(RigFiles, ShapesAreDeltasFromTheNeutral) {
    // A tiny rig with a layout file: deltas are shape − neutral, markers bound as given.
    const fs::path dir = test::temp_dir("rig_small");
    replay::write_obj(dir / "neutral.obj", octahedron());
    replay::write_obj(dir / "jawOpen.obj", octahedron(100, 3));
    MarkerLayout layout({{"A", MarkerGroup::Chin, 3}, {"B", MarkerGroup::Forehead, 2}});
    replay::write_layout_json(dir / "layout.json", layout);
    const FaceRig r = load_rig(dir, dir / "layout.json");
    ASSERT_EQ(r.shape_names, std::vector<std::string>{"jawOpen"});
    for (Eigen::Index v = 0; v < 6; ++v)
        EXPECT_LT((r.shape_deltas[0].row(v) - Eigen::RowVector3d(3, 0, 0)).norm(), 1e-4);
    ASSERT_EQ(r.layout.size(), 2 + 7);
    EXPECT_EQ(*r.layout[0].vertex, 3);
    EXPECT_EQ(r.layout[1].group, MarkerGroup::Forehead);
    EXPECT_EQ(r.layout.indices_in(MarkerGroup::Jig).size(), 7u);
    Positions P = marker_positions(r, ArkitWeights{{"jawOpen", 1.0}});
    EXPECT_LT((P.row(0) - Eigen::RowVector3d(3, -100, 0)).norm(), 1e-4);
    // Jig above the highest marker.
    for (int k = 0; k < 7; ++k) EXPECT_GT(r.jig_rest(k, 1), 100.0);
}

TEST(RigFiles, IctFaceKitLoadsWithAnAutomaticLayout) {
    MOFRAG_SHARED_DATA_OR_SKIP(neutral, "meshes/ict-facekit/generic_neutral_mesh.obj");
    const FaceRig& r = ict(neutral.parent_path());
    EXPECT_EQ(r.neutral.vertex_count(), 26719);
    EXPECT_GE(r.shape_count(), 50);
    ASSERT_TRUE(r.shape_index("jawOpen"));
    // README: centimetres; eye-centre distance 6.51 cm, so about 65 mm after scaling.
    const double height = r.neutral.V.col(1).maxCoeff() - r.neutral.V.col(1).minCoeff();
    EXPECT_GT(height, 200);
    ASSERT_EQ(r.layout.size(), 73);
    EXPECT_GE(r.layout.indices_in(MarkerGroup::LipUpper).size(), 8u);
    EXPECT_GE(r.layout.indices_in(MarkerGroup::LipLower).size(), 8u);
    Positions P0 = marker_positions(r, ArkitWeights{});
    Positions P1 = marker_positions(r, ArkitWeights{{"jawOpen", 1.0}});
    double closest = 1e9;
    for (int i = 0; i < P0.rows(); ++i)
        for (int j = i + 1; j < P0.rows(); ++j) closest = std::min(closest, (P0.row(i) - P0.row(j)).norm());
    EXPECT_GT(closest, 5.0);
    // Lower-lip markers ride the jaw, upper-lip markers do not.
    for (int i : r.layout.indices_in(MarkerGroup::LipLower)) EXPECT_GT((P1.row(i) - P0.row(i)).norm(), 10.0) << r.layout[i].name;
    const double jaw_max = r.shape_deltas[static_cast<size_t>(*r.shape_index("jawOpen"))].rowwise().norm().maxCoeff();
    for (int i : r.layout.indices_in(MarkerGroup::LipUpper))
        EXPECT_LT((P1.row(i) - P0.row(i)).norm(), 0.35 * jaw_max) << r.layout[i].name;
    // Markers sit on the face: the nose tip marker is the most forward face marker.
    const int nt = *r.layout.index_of("NT");
    for (int i = 0; i < r.layout.size(); ++i)
        if (r.layout[i].group != MarkerGroup::Jig) {
            EXPECT_LE(P0(i, 2), P0(nt, 2) + 1e-9) << r.layout[i].name;
        }
}

TEST(RigFiles, UnknownShapeOnAFileRigIsAClearError) {
    MOFRAG_SHARED_DATA_OR_SKIP(neutral, "meshes/ict-facekit/generic_neutral_mesh.obj");
    const FaceRig& r = ict(neutral.parent_path());
    try {
        posed_vertices(r, ArkitWeights{{"browInnerUp", 1.0}});  // ICT has only browInnerUp_L/_R
        FAIL() << "no error";
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("browInnerUp"), std::string::npos);
    }
}
