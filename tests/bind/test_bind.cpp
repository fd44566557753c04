#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>

#include "capture/vicon_server.h"
#include "live/player.h"
#include <mutex>
#include <thread>
#include <chrono>
#include "bind/bind.h"
#include "bind/binding_file.h"
#include "core/error.h"
#include "live/faces.h"
#include "live/offline.h"
#include "replay/pc2.h"
#include "replay/take_io.h"
#include "tests/bind/studio_take.h"
#include "tests/support/test_support.h"

namespace mofrag {
namespace {

namespace fs = std::filesystem;

std::vector<int> ict_landmarks(const fs::path& dir) {
    std::ifstream in(dir / "vertex_indices.json");
    return nlohmann::json::parse(in).at("idx_to_landmark_verts").get<std::vector<int>>();
}

double median_of(std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v.empty() ? 0 : v[v.size() / 2];
}

// The studio take and its binding, made once (binding is the slow part).
struct StudioCase {
    test::StudioTake s;
    bind::BindResult r;
};
const StudioCase& studio_case(const fs::path& ict) {
    static const StudioCase c = [&] {
        StudioCase sc;
        sc.s = test::studio_take(ict, ict_landmarks(ict));
        sc.r = bind::bind_take(sc.s.neutral_cm, ict / "generic_neutral_mesh.obj", sc.s.take, "studio.c3d", {});
        return sc;
    }();
    return c;
}

// Mean over frames and face-area vertices of |deformed − true|, mm.
double face_error(const std::vector<Eigen::MatrixX3d>& frames, const test::StudioTake& s) {
    double sum = 0;
    for (size_t k = 0; k < frames.size(); ++k)
        sum += (frames[k].topRows(test::kIctNarrowFace) - s.truth_mm[k]).rowwise().norm().mean();
    return sum / static_cast<double>(frames.size());
}

TEST(BindStudio, FindsUnitsAxesJigAndNeutral) {
    MOFRAG_SHARED_DATA_OR_SKIP(ict, "meshes/ict-facekit");
    const StudioCase& c = studio_case(ict);
    const bind::Binding& b = c.r.binding;
    EXPECT_EQ(b.mesh_units_mm, 10) << c.r.units_note;  // ICT is in cm
    EXPECT_EQ(b.up_axis, 'y') << c.r.up_note;          // and Y-up
    EXPECT_GT(c.r.landmarks.forward.z(), 0.9) << c.r.up_note;  // facing +z
    std::set<std::string> jig;
    for (const auto& j : b.jig) jig.insert(j.name);
    EXPECT_EQ(jig, (std::set<std::string>{"HB1", "HB2", "HB3", "HB4", "HB5"})) << c.r.jig_note;
    ASSERT_EQ(static_cast<int>(b.markers.size()), c.s.skin);
    // The script leaves these frames neutral: the chosen one must be one of them.
    const int k = static_cast<int>(b.neutral_frame);
    for (const auto& [name, bumps] : test::studio_script())
        for (const auto& [start, peak] : bumps) EXPECT_EQ(test::bump(k, start, peak), 0) << "frame " << k << " " << name;
    // The fit's scale: the same face in the same units.
    EXPECT_NEAR(b.take_to_mesh.scale, 1.0, 0.02);
    // Rotation: take → mesh is the inverse of the (neutral-frame) pose's rotation.
    const Eigen::Matrix3d Rt = c.s.pose[static_cast<size_t>(k)].linear().transpose();
    EXPECT_LT(Eigen::AngleAxisd(b.take_to_mesh.R * Rt.transpose()).angle(), 2 * M_PI / 180);
}

TEST(BindStudio, BoundVerticesAreNearTheTrueOnes) {
    MOFRAG_SHARED_DATA_OR_SKIP(ict, "meshes/ict-facekit");
    const StudioCase& c = studio_case(ict);
    const Eigen::MatrixX3d V = c.s.neutral_cm.V * 10;
    std::vector<double> err;
    for (int i = 0; i < c.s.skin; ++i) {
        const auto& m = c.r.binding.markers[static_cast<size_t>(i)];
        ASSERT_EQ(m.name, c.s.take.layout[i].name);
        err.push_back((V.row(m.vertex) - V.row(c.s.vertex[static_cast<size_t>(i)])).norm());
    }
    const double med = median_of(err), mx = *std::max_element(err.begin(), err.end());
    std::printf("[bind] studio take: %d skin markers, bound vertex vs true vertex: median %.2f mm, max %.2f mm; "
                "marker-to-surface median %.2f mm, max %.2f mm\n",
                c.s.skin, med, mx, c.r.median_mm, c.r.max_mm);
    EXPECT_LE(med, 2.0);
    EXPECT_LE(mx, 5.0);
    EXPECT_TRUE(c.r.flagged.empty());
}

TEST(BindStudio, GroupsFollowTheFace) {
    MOFRAG_SHARED_DATA_OR_SKIP(ict, "meshes/ict-facekit");
    const StudioCase& c = studio_case(ict);
    const auto lm = ict_landmarks(ict);
    // The lip-contour landmarks (rows 0..3: 50, 52 upper; 56, 58 lower) and the nose tip (row 6).
    const auto& M = c.r.binding.markers;
    EXPECT_EQ(M[0].group, MarkerGroup::LipUpper);
    EXPECT_EQ(M[1].group, MarkerGroup::LipUpper);
    EXPECT_EQ(M[2].group, MarkerGroup::LipLower);
    EXPECT_EQ(M[3].group, MarkerGroup::LipLower);
    EXPECT_EQ(M[6].group, MarkerGroup::Nose);
    // Every marker well above the brows is forehead, every one below the chin landmark's
    // level minus a margin is chin or jaw (ground truth: the ICT landmarks, mm).
    const Eigen::MatrixX3d V = c.s.neutral_cm.V * 10;
    const double brow = std::max(V(lm[19], 1), V(lm[24], 1)), chin = V(lm[8], 1);
    const double mouth = V(lm[62], 1);
    for (int i = 0; i < c.s.skin; ++i) {
        const double y = V(c.s.vertex[static_cast<size_t>(i)], 1);
        if (y > brow + 15) {
            EXPECT_EQ(M[static_cast<size_t>(i)].group, MarkerGroup::Forehead) << M[static_cast<size_t>(i)].name;
        }
        if (y < chin + 0.4 * (mouth - chin) && y < mouth - 20) {
            const MarkerGroup g = M[static_cast<size_t>(i)].group;
            EXPECT_TRUE(g == MarkerGroup::Chin || g == MarkerGroup::Jaw) << M[static_cast<size_t>(i)].name;
        }
    }
}

TEST(BindStudio, DeformThroughTheBindingIsAsGoodAsTheTrueLayout) {
    MOFRAG_SHARED_DATA_OR_SKIP(ict, "meshes/ict-facekit");
    const StudioCase& c = studio_case(ict);
    const fs::path dir = test::temp_dir("bind_deform");
    replay::write_take(dir / "studio.c3d", c.s.take);
    // The binding as bound, and the true one: the true vertices, the band where it is.
    bind::Binding found = c.r.binding;
    found.mesh = ict / "generic_neutral_mesh.obj";
    bind::write_binding(dir / "found.json", found);
    bind::Binding truth = found;
    const Eigen::MatrixX3d V = c.s.neutral_cm.V * 10;
    for (int i = 0; i < c.s.skin; ++i) {
        auto& m = truth.markers[static_cast<size_t>(i)];
        m.vertex = c.s.vertex[static_cast<size_t>(i)];
        m.head = m.surface = V.row(m.vertex).transpose();
        m.distance_mm = 0;
    }
    truth.jig.clear();
    for (size_t j = 0; j < c.s.band_mesh_mm.size(); ++j)
        truth.jig.push_back({"HB" + std::to_string(j + 1), c.s.band_mesh_mm[j]});
    bind::write_binding(dir / "truth.json", truth);
    double err[2], rest_err[2];
    for (int w = 0; w < 2; ++w) {
        live::DeformJob job;
        job.binding = dir / (w ? "truth.json" : "found.json");
        job.markers = dir / "studio.c3d";
        job.out = dir / (w ? "truth.pc2" : "found.pc2");
        const live::DeformSummary sum = live::deform_take(job);
        EXPECT_EQ(sum.frames, c.s.take.frame_count());
        const auto frames = replay::read_pc2(job.out);
        err[w] = face_error(frames, c.s);
        // The rest face: the frames the script leaves neutral (no shape weighted).
        double sum_rest = 0;
        int n_rest = 0;
        const Eigen::MatrixX3d rest = c.s.neutral_cm.V.topRows(test::kIctNarrowFace) * 10;
        for (size_t k = 0; k < frames.size(); ++k) {
            if ((c.s.truth_mm[k] - rest).cwiseAbs().maxCoeff() > 1e-9) continue;
            sum_rest += (frames[k].topRows(test::kIctNarrowFace) - c.s.truth_mm[k]).rowwise().norm().mean();
            ++n_rest;
        }
        ASSERT_GT(n_rest, 30);
        rest_err[w] = sum_rest / n_rest;
    }
    std::printf("[bind] rest frames (no shape weighted): face error bound %.3f mm, true layout %.3f mm\n", rest_err[0],
                rest_err[1]);
    EXPECT_LT(rest_err[0], 0.5);
    std::printf("[bind] deformed face area (vertices 0..6705) vs true expressions, mean over %lld frames: "
                "bound %.3f mm, true layout %.3f mm (ratio %.3f)\n",
                static_cast<long long>(c.s.take.frame_count()), err[0], err[1], err[0] / err[1]);
    EXPECT_LE(err[0], 1.10 * err[1]);
}

// The live monitor on a loopback feed of the studio take drives the user's mesh through the
// binding: published faces follow the true expression meshes, and they move (a face stuck
// at rest would be as far from the truth as the expressions are from neutral).
TEST(BindStudio, LiveFeedDrivesTheBoundMesh) {
    MOFRAG_SHARED_DATA_OR_SKIP(ict, "meshes/ict-facekit");
    const StudioCase& c = studio_case(ict);
    const fs::path dir = test::temp_dir("bind_feed");
    bind::Binding found = c.r.binding;
    found.mesh = ict / "generic_neutral_mesh.obj";
    bind::write_binding(dir / "found.json", found);
    live::PlayerOptions po;
    po.face = live::load_face("none", std::nullopt, std::nullopt, dir / "found.json");
    po.face_source = (dir / "found.json").string();
    ASSERT_TRUE(po.face);

    capture::ServerOptions so;
    so.port = 0;
    so.loop = true;
    so.log = [](const std::string&) {};
    capture::ViconServer server(capture::take_script(c.s.take, "actor", 120), so);
    server.start();
    std::mutex mu;
    std::vector<std::shared_ptr<const ViewState>> got;
    live::Player player("127.0.0.1", server.port(), po, [&](std::shared_ptr<const ViewState> v) {
        std::lock_guard<std::mutex> lock(mu);
        if (v->mesh && v->V) got.push_back(std::move(v));
    });
    player.start();
    const auto t0 = std::chrono::steady_clock::now();
    while (std::chrono::steady_clock::now() - t0 < std::chrono::seconds(60)) {
        {
            std::lock_guard<std::mutex> lock(mu);
            if (got.size() >= 150) break;
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    player.stop();
    server.stop();
    ASSERT_GE(got.size(), 150u) << player.face_note();
    const std::int64_t N = c.s.take.frame_count(), first = c.s.take.first_frame;
    double err = 0, motion = 0;
    int moving = 0;
    for (const auto& v : got) {
        const auto k = static_cast<size_t>(((v->frame_index - first) % N + N) % N);
        const Eigen::MatrixX3d Vd = v->V->cast<double>().topRows(test::kIctNarrowFace);
        const Eigen::MatrixX3d rest = c.s.neutral_cm.V.topRows(test::kIctNarrowFace) * 10;
        const double e = (Vd - c.s.truth_mm[k]).rowwise().norm().mean();
        const double m = (c.s.truth_mm[k] - rest).rowwise().norm().maxCoeff();
        if (m < 3) continue;  // a neutral stretch of the script
        ++moving;
        err += e;
        motion += (Vd - rest).rowwise().norm().maxCoeff() / m;
    }
    ASSERT_GT(moving, 20);
    err /= moving;
    motion /= moving;
    std::printf("[bind] live feed, %d published faces in expression: mean error %.3f mm, face motion %.2f of the true\n",
                moving, err, motion);
    EXPECT_LT(err, 1.0);  // mm; the offline deform of the same take is about 0.5 mm
    EXPECT_GT(motion, 0.7);
}

TEST(BindStudio, LandmarksGiveTheInitialGuess) {
    MOFRAG_SHARED_DATA_OR_SKIP(ict, "meshes/ict-facekit");
    const StudioCase& c = studio_case(ict);
    // Four markers named with their true vertices (ground truth), the rest found.
    bind::BindOptions o;
    for (int i : {0, 3, 6, 20}) o.landmarks[c.s.take.layout[i].name] = c.s.vertex[static_cast<size_t>(i)];
    const bind::BindResult r = bind::bind_take(c.s.neutral_cm, ict / "generic_neutral_mesh.obj", c.s.take, "studio.c3d", o);
    ASSERT_EQ(static_cast<int>(r.binding.markers.size()), c.s.skin);
    const Eigen::MatrixX3d V = c.s.neutral_cm.V * 10;
    for (int i = 0; i < c.s.skin; ++i)
        EXPECT_LT((V.row(r.binding.markers[static_cast<size_t>(i)].vertex) - V.row(c.s.vertex[static_cast<size_t>(i)])).norm(), 2.0)
            << r.binding.markers[static_cast<size_t>(i)].name;
    o.landmarks["NO_SUCH_MARKER"] = 1;
    EXPECT_THROW(bind::bind_take(c.s.neutral_cm, ict / "generic_neutral_mesh.obj", c.s.take, "studio.c3d", o), FormatError);
}

TEST(BindFile, RoundTripsAndResolvesTheMeshBesideIt) {
    const fs::path dir = test::temp_dir("bind_file");
    fs::create_directories(dir / "meshes");
    bind::Binding b;
    b.mesh = dir / "meshes" / "face.obj";
    b.mesh_units_mm = 10;
    b.up_axis = 'z';
    b.take = "t.c3d";
    b.neutral_frame = 12;
    b.take_to_mesh.scale = 1.05;
    b.take_to_mesh.R = Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
    b.take_to_mesh.t = Eigen::Vector3d(1, -2, 3.5);
    for (int i = 0; i < 5; ++i)
        b.markers.push_back({"m" + std::to_string(i), i % 2 ? MarkerGroup::Cheek : MarkerGroup::LipLower, i * 7, 0.25 * i,
                             Eigen::Vector3d(i, i * i, 1), Eigen::Vector3d(i, 2.0 * i, -1)});
    b.jig.push_back({"j", Eigen::Vector3d(4, 5, 6)});
    b.jig.push_back({"k", Eigen::Vector3d(40, 5, 6)});
    b.jig.push_back({"l", Eigen::Vector3d(4, 50, 6)});
    bind::write_binding(dir / "b.json", b);
    EXPECT_EQ(nlohmann::json::parse(test::read_file(dir / "b.json")).at("mesh"), "meshes/face.obj");
    const bind::Binding r = bind::read_binding(dir / "b.json");
    EXPECT_EQ(fs::weakly_canonical(r.mesh), fs::weakly_canonical(b.mesh));
    EXPECT_EQ(r.mesh_units_mm, 10);
    EXPECT_EQ(r.up_axis, 'z');
    EXPECT_EQ(r.neutral_frame, 12);
    EXPECT_NEAR(r.take_to_mesh.scale, 1.05, 1e-12);
    EXPECT_LT((r.take_to_mesh.R - b.take_to_mesh.R).cwiseAbs().maxCoeff(), 1e-12);
    ASSERT_EQ(r.markers.size(), 5u);
    EXPECT_EQ(r.markers[3].group, MarkerGroup::Cheek);
    EXPECT_EQ(r.markers[3].vertex, 21);
    EXPECT_EQ(r.markers[4].head, Eigen::Vector3d(4, 16, 1));
    ASSERT_EQ(r.jig.size(), 3u);
    EXPECT_EQ(r.jig[0].rest, Eigen::Vector3d(4, 5, 6));
    EXPECT_EQ(r.jig[2].name, "l");
    // Its mesh is missing: one clear error naming the mesh and the binding.
    try {
        live::load_face("none", std::nullopt, std::nullopt, dir / "b.json");
        FAIL() << "no error";
    } catch (const IoError& e) {
        EXPECT_NE(std::string(e.what()).find("face.obj"), std::string::npos) << e.what();
        EXPECT_NE(std::string(e.what()).find("b.json"), std::string::npos) << e.what();
    }
    EXPECT_THROW(live::load_face("none", fs::path("x.obj"), std::nullopt, dir / "b.json"), UsageError);
}

TEST(BindFile, RejectsOtherFilesAndVersions) {
    const fs::path dir = test::temp_dir("bind_bad");
    test::write_file(dir / "layout.json", R"({"markers":[]})");
    EXPECT_THROW(bind::read_binding(dir / "layout.json"), FormatError);
    test::write_file(dir / "v9.json", R"({"format":"mofrag-binding","version":9})");
    try {
        bind::read_binding(dir / "v9.json");
        FAIL() << "no error";
    } catch (const FormatError& e) {
        EXPECT_NE(std::string(e.what()).find("version 9"), std::string::npos) << e.what();
    }
    EXPECT_THROW(bind::read_binding(dir / "none.json"), IoError);
}

TEST(BindRigid, FindsTheRigidClusterOnly) {
    // Three markers on a rigid body that turns and moves; three others that move freely.
    Take t;
    t.layout = MarkerLayout::from_names({"a", "r1", "b", "r2", "c", "r3"});
    t.rate_hz = 60;
    for (int k = 0; k < 200; ++k) {
        MarkerFrame f(6);
        const Eigen::Isometry3d T = Eigen::Translation3d(10.0 * k, 0, 1000) * Eigen::AngleAxisd(0.01 * k, Eigen::Vector3d::UnitZ());
        f.set(1, T * Eigen::Vector3d(0, 0, 0));
        f.set(3, T * Eigen::Vector3d(100, 0, 0));
        f.set(5, T * Eigen::Vector3d(0, 80, 20));
        // Each moves along the line from the body's first marker: its distances change by mm.
        f.set(0, T * (Eigen::Vector3d(30, 30, 0) * (1 + 0.05 * std::sin(0.2 * k))));
        f.set(2, T * (Eigen::Vector3d(-40, 10, 5) * (1 + 0.04 * std::cos(0.3 * k))));
        f.set(4, T * (Eigen::Vector3d(60, -50, 0) * (1 + 0.01 * (k % 7))));
        t.frames.push_back(f);
    }
    EXPECT_EQ(bind::rigid_cluster(t, 0.5), (std::vector<int>{1, 3, 5}));
}

TEST(BindRealTake, Sample29BindsToTheIctMesh) {
    MOFRAG_SHARED_DATA_OR_SKIP(ict, "meshes/ict-facekit");
    MOFRAG_SHARED_DATA_OR_SKIP(c3d, "c3d/sample_29__Facial-Sing.c3d");
    const Take take = replay::read_take(c3d);
    const Mesh mesh = replay::read_obj(ict / "generic_neutral_mesh.obj");
    const bind::BindResult r = bind::bind_take(mesh, ict / "generic_neutral_mesh.obj", take, c3d.string(), {});
    const bind::Binding& b = r.binding;
    std::printf("[bind] sample_29: %zu face markers, %zu jig; surface distance median %.2f, max %.2f mm; %s; %s\n",
                b.markers.size(), b.jig.size(), r.median_mm, r.max_mm, r.neutral_note.c_str(), r.up_note.c_str());
    EXPECT_GE(b.jig.size(), 3u) << r.jig_note;
    // Every marker is bound, in the jig or left out as rarely seen (Unlabeled1: 15 gaps).
    EXPECT_EQ(b.markers.size() + b.jig.size() + r.left_out.size(), static_cast<size_t>(take.layout.size()));
    EXPECT_EQ(r.left_out, std::vector<std::string>{"Unlabeled1"});
    EXPECT_EQ(b.mesh_units_mm, 10);
    EXPECT_EQ(b.up_axis, 'y');
    for (const auto& m : b.markers) EXPECT_LT(m.distance_mm, 12.0) << m.name;  // an actor is not the ICT face
    EXPECT_LT(r.median_mm, 4.0);
    // The jig sits off the skin.
    std::set<MarkerGroup> groups;
    for (const auto& m : b.markers) groups.insert(m.group);
    EXPECT_TRUE(groups.count(MarkerGroup::LipUpper) && groups.count(MarkerGroup::LipLower));
    EXPECT_TRUE(groups.count(MarkerGroup::Jaw) || groups.count(MarkerGroup::Chin));
    EXPECT_NEAR(b.take_to_mesh.scale, 1.0, 0.3);
}

}  // namespace
}  // namespace mofrag

namespace mofrag {
namespace {
// Writes the studio take for a look with `mofrag bind` (MOFRAG_BIND_DUMP=FOLDER).
// The studio take as a studio hands it over, a C3D file, through `mofrag bind`: the binding
// file holds the true vertex of every skin marker and the head band as the jig.
TEST(BindStudio, CommandLineOnTheWrittenTake) {
    if (!fs::exists(test::mofrag_binary())) GTEST_SKIP() << "mofrag binary not built";
    MOFRAG_SHARED_DATA_OR_SKIP(ict, "meshes/ict-facekit");
    const auto s = test::studio_take(ict, ict_landmarks(ict));
    const fs::path dir = test::temp_dir("bind_studio_cli");
    replay::write_take(dir / "studio.c3d", s.take);
    const auto r = test::run_command(test::mofrag_binary().string() + " bind --mesh '" +
                                     (ict / "generic_neutral_mesh.obj").string() + "' --markers '" +
                                     (dir / "studio.c3d").string() + "' --out '" + (dir / "b.json").string() + "'");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const auto j = nlohmann::json::parse(test::read_file(dir / "b.json"));
    std::set<std::string> jig;
    for (const auto& m : j.at("jig")) jig.insert(m.at("name").get<std::string>());
    EXPECT_EQ(jig, (std::set<std::string>{"HB1", "HB2", "HB3", "HB4", "HB5"}));
    int right = 0, bound = 0;
    for (const auto& m : j.at("markers")) {
        const auto row = s.take.layout.index_of(m.at("name").get<std::string>());
        ASSERT_TRUE(row) << m.at("name");
        if (*row >= s.skin) continue;
        ++bound;
        right += m.at("vertex").get<int>() == s.vertex[static_cast<size_t>(*row)];
    }
    EXPECT_EQ(bound, s.skin);
    EXPECT_GE(right, s.skin - 2);  // a marker may land on a neighbouring vertex of its triangle
}
}  // namespace
}  // namespace mofrag
