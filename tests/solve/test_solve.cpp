#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cstring>
#include <thread>
#include <functional>
#include <map>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>

#include "bind/binding_file.h"
#include "core/error.h"
#include "core/take.h"
#include "deform/face_binding.h"
#include "replay/live_link_csv.h"
#include "replay/take_io.h"
#include "solve/box_qp.h"
#include "solve/rig.h"
#include "solve/solver.h"
#include "tests/stream/udp_receiver.h"
#include "tests/support/test_support.h"
#include "tests/viewer/display.h"

#include <csignal>

// Heap allocations made while counting (the solver's per-frame path must make none): malloc
// itself is counted, so Eigen's allocations are seen as well as operator new's. Not under
// AddressSanitizer, which owns malloc.
#if defined(__SANITIZE_ADDRESS__)
#define MOFRAG_COUNTS_MALLOC 0
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define MOFRAG_COUNTS_MALLOC 0
#endif
#endif
#ifndef MOFRAG_COUNTS_MALLOC
#define MOFRAG_COUNTS_MALLOC 1
#endif
namespace {
bool g_counting = false;
long g_allocations = 0;
}  // namespace
#if MOFRAG_COUNTS_MALLOC
extern "C" {
void* __libc_malloc(std::size_t);
void* __libc_calloc(std::size_t, std::size_t);
void* __libc_realloc(void*, std::size_t);
void* malloc(std::size_t n) {
    if (g_counting) ++g_allocations;
    return __libc_malloc(n);
}
void* calloc(std::size_t n, std::size_t m) {
    if (g_counting) ++g_allocations;
    return __libc_calloc(n, m);
}
void* realloc(void* p, std::size_t n) {
    if (g_counting) ++g_allocations;
    return __libc_realloc(p, n);
}
}
#endif

namespace mofrag {
namespace {

namespace fs = std::filesystem;

// ---- box QP against enumeration ---------------------------------------------------------

// The minimiser by enumeration: every variable at its lower bound, its upper bound or free;
// the one assignment whose free solve lies in the box and satisfies KKT.
Eigen::VectorXd brute_force(const Eigen::MatrixXd& Q, const Eigen::VectorXd& c) {
    const int n = static_cast<int>(c.size());
    int combos = 1;
    for (int i = 0; i < n; ++i) combos *= 3;
    for (int code = 0; code < combos; ++code) {
        std::vector<int> kind(static_cast<size_t>(n));
        for (int i = 0, k = code; i < n; ++i, k /= 3) kind[static_cast<size_t>(i)] = k % 3;  // 0 lo, 1 hi, 2 free
        Eigen::VectorXd w = Eigen::VectorXd::Zero(n);
        std::vector<int> F;
        for (int i = 0; i < n; ++i) {
            if (kind[static_cast<size_t>(i)] == 1) w[i] = 1;
            if (kind[static_cast<size_t>(i)] == 2) F.push_back(i);
        }
        const int m = static_cast<int>(F.size());
        Eigen::MatrixXd A(m, m);
        Eigen::VectorXd b(m);
        for (int a = 0; a < m; ++a) {
            b[a] = c[F[static_cast<size_t>(a)]];
            for (int j = 0; j < n; ++j)
                if (kind[static_cast<size_t>(j)] != 2) b[a] -= Q(F[static_cast<size_t>(a)], j) * w[j];
            for (int bb = 0; bb < m; ++bb) A(a, bb) = Q(F[static_cast<size_t>(a)], F[static_cast<size_t>(bb)]);
        }
        const Eigen::VectorXd x = m ? Eigen::VectorXd(A.llt().solve(b)) : Eigen::VectorXd();
        bool ok = true;
        for (int a = 0; a < m; ++a) {
            ok &= x[a] > 0 && x[a] < 1;
            w[F[static_cast<size_t>(a)]] = x[a];
        }
        if (!ok) continue;
        const Eigen::VectorXd g = Q * w - c;
        for (int i = 0; i < n; ++i) {
            if (kind[static_cast<size_t>(i)] == 0) ok &= g[i] >= -1e-12;
            if (kind[static_cast<size_t>(i)] == 1) ok &= g[i] <= 1e-12;
        }
        if (ok) return w;
    }
    ADD_FAILURE() << "no KKT point found by enumeration";
    return Eigen::VectorXd::Zero(n);
}

TEST(BoxQp, FindsTheExactMinimiserOfRandomProblems) {
    std::mt19937 rng(11);
    std::normal_distribution<double> N(0, 1);
    int with_bounds = 0;
    for (int trial = 0; trial < 200; ++trial) {
        const int n = 1 + trial % 7;
        Eigen::MatrixXd A(n + 3, n);
        for (int i = 0; i < A.rows(); ++i)
            for (int j = 0; j < n; ++j) A(i, j) = N(rng);
        // Correlated columns, as rig shapes are.
        if (n > 1) A.col(1) = 0.9 * A.col(0) + 0.1 * A.col(1);
        Eigen::MatrixXd Q = A.transpose() * A;
        Q.diagonal().array() += 1e-3;
        Eigen::VectorXd c(n);
        for (int i = 0; i < n; ++i) c[i] = 2 * N(rng);
        const Eigen::VectorXd truth = brute_force(Q, c);
        for (int i = 0; i < n; ++i) with_bounds += (truth[i] == 0 || truth[i] == 1) ? 1 : 0;
        Eigen::VectorXd w = Eigen::VectorXd::Constant(n, 0.5);
        solve::BoxQpWorkspace ws(n);
        const solve::BoxQpResult r =
            solve::box_qp(Q, c, Eigen::VectorXd::Zero(n), Eigen::VectorXd::Ones(n), w, ws);
        EXPECT_TRUE(r.exact) << "trial " << trial;
        EXPECT_LT((w - truth).cwiseAbs().maxCoeff(), 1e-8) << "trial " << trial << ": " << w.transpose() << " vs "
                                                            << truth.transpose();
    }
    EXPECT_GT(with_bounds, 100);  // the bounds really were active in many of them
}

// ---- a small rig on disk -----------------------------------------------------------------

// A 7 × 7 grid of vertices 10 mm apart on a bumpy sheet (so no 4 markers are coplanar),
// triangulated; shapes move every vertex by seeded random offsets up to a few mm.
struct SmallRig {
    fs::path dir;
    Mesh neutral;
    std::map<std::string, Eigen::MatrixX3d> delta;  // by file stem
};

void write_obj(const fs::path& p, const Eigen::MatrixX3d& V, const Eigen::MatrixX3i& F) {
    std::ostringstream o;
    o.precision(10);
    for (int i = 0; i < V.rows(); ++i) o << "v " << V(i, 0) << ' ' << V(i, 1) << ' ' << V(i, 2) << '\n';
    for (int i = 0; i < F.rows(); ++i) o << "f " << F(i, 0) + 1 << ' ' << F(i, 1) + 1 << ' ' << F(i, 2) + 1 << '\n';
    test::write_file(p, o.str());
}

const std::vector<std::string>& small_rig_shapes() {
    static const std::vector<std::string> s = {"jawOpen",       "mouthSmile_L", "mouthSmile_R", "cheekPuff_L",
                                               "cheekPuff_R",   "browDown_L",   "browDown_R",   "mouthPucker",
                                               "eyeBlink_L",    "cheekRaiser_L"};
    return s;
}

SmallRig small_rig(const std::string& tag) {
    SmallRig r;
    r.dir = test::temp_dir(tag);
    const int n = 7;
    r.neutral.V.resize(n * n, 3);
    for (int y = 0; y < n; ++y)
        for (int x = 0; x < n; ++x)
            r.neutral.V.row(y * n + x) << 10.0 * x, 10.0 * y, 3 * std::sin(0.9 * x) * std::cos(0.7 * y) + 0.2 * x * y;
    r.neutral.F.resize(2 * (n - 1) * (n - 1), 3);
    int f = 0;
    for (int y = 0; y + 1 < n; ++y)
        for (int x = 0; x + 1 < n; ++x) {
            const int a = y * n + x;
            r.neutral.F.row(f++) << a, a + 1, a + n + 1;
            r.neutral.F.row(f++) << a, a + n + 1, a + n;
        }
    write_obj(r.dir / "neutral.obj", r.neutral.V, r.neutral.F);
    std::mt19937 rng(5);
    std::uniform_real_distribution<double> U(-3, 3);
    for (const std::string& s : small_rig_shapes()) {
        Eigen::MatrixX3d D = Eigen::MatrixX3d::Zero(n * n, 3);
        for (int i = 0; i < n * n; ++i)
            for (int k = 0; k < 3; ++k) D(i, k) = U(rng);
        if (s == "eyeBlink_L") {  // moves one corner only, where no marker sits
            D.setZero();
            D(n * n - 1, 1) = -4;
        }
        r.delta[s] = D;
        write_obj(r.dir / (s + ".obj"), r.neutral.V + D, r.neutral.F);
    }
    return r;
}

// Marker k on vertex vertex_of(k): every vertex but the top row (so the last corner has none).
constexpr int kSmallMarkers = 42;
int vertex_of(int k) { return k; }

TEST(Rig, ReadsArkitShapesSumsSidesAndListsTheRest) {
    const SmallRig r = small_rig("rig_read");
    const solve::Rig rig = solve::read_rig(r.dir, 1);
    EXPECT_EQ(rig.neutral.vertex_count(), 49);
    const int jaw = *arkit_shape_index("JawOpen"), puff = *arkit_shape_index("CheekPuff"),
              smile_l = *arkit_shape_index("MouthSmileLeft");
    ASSERT_TRUE(rig.has(jaw) && rig.has(puff) && rig.has(smile_l));
    EXPECT_LT((rig.delta[static_cast<size_t>(jaw)] - r.delta.at("jawOpen")).cwiseAbs().maxCoeff(), 1e-6);
    // ARKit has one CheekPuff: the rig's two sides together.
    EXPECT_LT((rig.delta[static_cast<size_t>(puff)] - r.delta.at("cheekPuff_L") - r.delta.at("cheekPuff_R"))
                  .cwiseAbs()
                  .maxCoeff(),
              1e-6);
    EXPECT_EQ(rig.sources[static_cast<size_t>(puff)].size(), 2u);
    EXPECT_EQ(rig.shape_count(), 8);  // jaw, smile ×2, puff (one of two files), brow down ×2, pucker, blink
    EXPECT_EQ(rig.ignored, std::vector<std::string>{"cheekRaiser_L"});
    // In cm: positions × 10.
    const solve::Rig cm = solve::read_rig(r.dir, 10);
    EXPECT_NEAR(cm.neutral.V(8, 0), 10 * r.neutral.V(8, 0), 1e-9);
}

std::string error_of(const std::function<void()>& f) {
    try {
        f();
    } catch (const Error& e) {
        return e.what();
    }
    return "";
}

TEST(Rig, SaysWhatIsWrongWithAFolder) {
    const SmallRig r = small_rig("rig_errors");
    EXPECT_NE(error_of([&] { solve::read_rig(r.dir / "nope"); }).find("no such rig folder"), std::string::npos);
    const fs::path none = test::temp_dir("rig_no_neutral");
    fs::copy_file(r.dir / "jawOpen.obj", none / "jawOpen.obj");
    EXPECT_NE(error_of([&] { solve::read_rig(none); }).find("no neutral mesh"), std::string::npos);
    const fs::path other = test::temp_dir("rig_other_count");
    fs::copy_file(r.dir / "neutral.obj", other / "neutral.obj");
    write_obj(other / "jawOpen.obj", r.neutral.V.topRows(20), Eigen::MatrixX3i(0, 3));
    const std::string e = error_of([&] { solve::read_rig(other); });
    EXPECT_NE(e.find("jawOpen.obj: 20 vertices, the neutral neutral.obj has 49"), std::string::npos) << e;
    const fs::path no_shape = test::temp_dir("rig_no_shape");
    fs::copy_file(r.dir / "neutral.obj", no_shape / "neutral.obj");
    fs::copy_file(r.dir / "cheekRaiser_L.obj", no_shape / "cheekRaiser_L.obj");
    EXPECT_NE(error_of([&] { solve::read_rig(no_shape); }).find("no shape OBJ is named as an ARKit shape"),
              std::string::npos);
}

// The binding of the small rig: markers on their vertices, a 4-marker head band above it.
deform::FaceBinding small_binding(const solve::Rig& rig, Positions* band) {
    std::vector<MarkerInfo> info;
    for (int k = 0; k < kSmallMarkers; ++k) info.push_back({"M" + std::to_string(k), MarkerGroup::Other, vertex_of(k)});
    *band = Positions(4, 3);
    *band << 0, 80, 20, 60, 80, 20, 30, 90, 35, 30, 75, 40;
    for (int j = 0; j < 4; ++j) info.push_back({"HB" + std::to_string(j), MarkerGroup::Jig, std::nullopt});
    return deform::bind_layout(std::make_shared<const Mesh>(rig.neutral), MarkerLayout(info), *band, "small");
}

MarkerFrame head_frame(const solve::Rig& rig, const MarkerLayout& layout, const std::array<float, kArkitShapeCount>& w) {
    const Eigen::MatrixX3d V = solve::posed_rig(rig, w);
    MarkerFrame f(layout.size());
    for (int k = 0; k < kSmallMarkers; ++k) f.set(k, V.row(vertex_of(k)).transpose());
    return f;
}

std::array<float, kArkitShapeCount> weights_of(std::initializer_list<std::pair<const char*, float>> l) {
    std::array<float, kArkitShapeCount> w{};
    for (const auto& [n, v] : l) w[static_cast<size_t>(*arkit_shape_index(n))] = v;
    return w;
}

TEST(Solver, RecoversKnownWeightsExactlyWithinTheBounds) {
    const SmallRig r = small_rig("solver_exact");
    const solve::Rig rig = solve::read_rig(r.dir);
    Positions band;
    const deform::FaceBinding b = small_binding(rig, &band);
    MarkerLayout layout = b.face;
    solve::SolverOptions o;
    o.temporal_mm2 = 0;
    o.ridge_mm2 = 1e-9;
    o.symmetry_mm2 = o.opposition_mm2 = 0;
    solve::Solver solver(rig, b, layout, o);
    // The blink moves only the corner vertex, which has no marker: not solved.
    const int blink = *arkit_shape_index("EyeBlinkLeft");
    EXPECT_EQ(std::count(solver.active_shapes().begin(), solver.active_shapes().end(), blink), 0);
    EXPECT_EQ(solver.active_shapes().size(), 7u);
    const auto truth = weights_of({{"JawOpen", 0.4f}, {"MouthSmileLeft", 0.75f}, {"CheekPuff", 0.2f},
                                   {"BrowDownRight", 1.0f}, {"EyeBlinkLeft", 0.9f}});
    MarkerFrame f = head_frame(rig, layout, truth);
    FaceWeights out;
    solver.solve(f, Eigen::Isometry3d::Identity(), &out);
    EXPECT_TRUE(out.valid);
    EXPECT_TRUE(solver.last_qp().exact);
    for (int s = 0; s < kArkitShapeCount; ++s) {
        const float want = s == blink ? 0.f : truth[static_cast<size_t>(s)];
        EXPECT_NEAR(out.shapes[static_cast<size_t>(s)], want, 1e-5) << kArkitShapeNames[static_cast<size_t>(s)];
    }
    // Beyond the bounds: 1.4 of a shape comes back as 1, −0.5 as 0.
    f = head_frame(rig, layout, weights_of({{"JawOpen", 1.4f}, {"MouthPucker", -0.5f}}));
    solver.solve(f, Eigen::Isometry3d::Identity(), &out);
    EXPECT_FLOAT_EQ(out.shapes[static_cast<size_t>(*arkit_shape_index("JawOpen"))], 1.0f);
    EXPECT_FLOAT_EQ(out.shapes[static_cast<size_t>(*arkit_shape_index("MouthPucker"))], 0.0f);
    // Occluded markers leave the fit: still exact with a third of them gone.
    f = head_frame(rig, layout, truth);
    for (int k = 0; k < kSmallMarkers; k += 3) f.state[static_cast<size_t>(k)] = SampleState::Occluded;
    solver.solve(f, Eigen::Isometry3d::Identity(), &out);
    EXPECT_TRUE(out.valid);
    EXPECT_NEAR(out.shapes[static_cast<size_t>(*arkit_shape_index("MouthSmileLeft"))], 0.75f, 1e-5);
    EXPECT_NEAR(out.shapes[static_cast<size_t>(*arkit_shape_index("BrowDownRight"))], 1.0f, 1e-5);
    // Too few markers: the last weights stand, marked invalid.
    MarkerFrame empty(layout.size());
    empty.set(0, f.P.row(0).transpose());
    solver.solve(empty, Eigen::Isometry3d::Identity(), &out);
    EXPECT_FALSE(out.valid);
    EXPECT_NEAR(out.shapes[static_cast<size_t>(*arkit_shape_index("MouthSmileLeft"))], 0.75f, 1e-5);
}

TEST(Solver, OppositeShapesDoNotFight) {
    // MouthLeft = −MouthRight exactly here, so markers of MouthLeft 0.3 fit (0.3 + t, t) for
    // any t: the least-squares term alone cannot tell them apart. The opposition prior (a
    // cost on both at once) leaves the one answer without the fight, (0.3, 0).
    const SmallRig r = small_rig("solver_opposite");
    write_obj(r.dir / "mouthLeft.obj", r.neutral.V + r.delta.at("mouthPucker"), r.neutral.F);
    write_obj(r.dir / "mouthRight.obj", r.neutral.V - r.delta.at("mouthPucker"), r.neutral.F);
    fs::remove(r.dir / "mouthPucker.obj");
    const solve::Rig rig = solve::read_rig(r.dir);
    Positions band;
    const deform::FaceBinding b = small_binding(rig, &band);
    solve::SolverOptions o;
    o.temporal_mm2 = 0;
    o.ridge_mm2 = 1e-9;
    o.symmetry_mm2 = 0;
    o.opposition_mm2 = 5;
    solve::Solver solver(rig, b, b.face, o);
    FaceWeights out;
    const int left = *arkit_shape_index("MouthLeft"), right = *arkit_shape_index("MouthRight");
    // Start from both at 0.5 (a fight), then a face with MouthLeft 0.3.
    std::array<float, kArkitShapeCount> start{};
    start[static_cast<size_t>(left)] = start[static_cast<size_t>(right)] = 0.5f;
    solver.solve(head_frame(rig, b.face, start), Eigen::Isometry3d::Identity(), &out);
    solver.solve(head_frame(rig, b.face, weights_of({{"MouthLeft", 0.3f}})), Eigen::Isometry3d::Identity(), &out);
    EXPECT_NEAR(out.shapes[static_cast<size_t>(left)], 0.3f, 1e-4);
    EXPECT_NEAR(out.shapes[static_cast<size_t>(right)], 0.0f, 1e-4);
}

TEST(Solver, PerFrameSolveDoesNotAllocate) {
    if (!MOFRAG_COUNTS_MALLOC) GTEST_SKIP() << "allocations are not counted under AddressSanitizer";
    const SmallRig r = small_rig("solver_alloc");
    const solve::Rig rig = solve::read_rig(r.dir);
    Positions band;
    const deform::FaceBinding b = small_binding(rig, &band);
    solve::Solver solver(rig, b, b.face);
    MarkerFrame f = head_frame(rig, b.face, weights_of({{"JawOpen", 0.4f}, {"MouthSmileRight", 0.6f}}));
    f.state[3] = SampleState::Occluded;  // the downdate path too
    FaceWeights out;
    solver.solve(f, Eigen::Isometry3d::Identity(), &out);  // warm
    // The counter sees an allocation when there is one (of Eigen's and of operator new's).
    g_allocations = 0;
    g_counting = true;
    {
        Eigen::VectorXd v = Eigen::VectorXd::Zero(100);
        std::vector<int> u(10);
        EXPECT_GT(v.size() + static_cast<Eigen::Index>(u.size()), 0);
    }
    g_counting = false;
    EXPECT_EQ(g_allocations, 2);
    g_allocations = 0;
    g_counting = true;
    for (int k = 0; k < 20; ++k) solver.solve(f, Eigen::Isometry3d::Identity(), &out);
    g_counting = false;
    EXPECT_EQ(g_allocations, 0);
    EXPECT_NEAR(out.shapes[static_cast<size_t>(*arkit_shape_index("MouthSmileRight"))], 0.6f, 0.01f);
}

TEST(HeadMotion, RecoversYawPitchRollAndTranslationInTheHeadsAxes) {
    // A Y-up head (lateral x, up y, front z) standing in a Z-up capture space at some place.
    Eigen::Isometry3d rest = Eigen::Isometry3d::Identity();
    rest.translate(Eigen::Vector3d(800, -500, 1500));
    rest.rotate(Eigen::AngleAxisd(0.7, Eigen::Vector3d::UnitZ()));
    rest.rotate(Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitX()));
    const double yaw = 0.3, pitch = -0.2, roll = 0.1;
    Eigen::Isometry3d pose = rest;
    pose.translate(Eigen::Vector3d(5, -7, 12));  // in head axes
    pose.rotate(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitY()));
    pose.rotate(Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitX()));
    pose.rotate(Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitZ()));
    const solve::HeadMotion m = solve::head_motion(rest, pose, solve::head_axes('y'));
    EXPECT_NEAR(m.ypr_rad.x(), yaw, 1e-12);
    EXPECT_NEAR(m.ypr_rad.y(), pitch, 1e-12);
    EXPECT_NEAR(m.ypr_rad.z(), roll, 1e-12);
    EXPECT_LT((m.translation_mm - Eigen::Vector3d(5, -7, 12)).norm(), 1e-9);
    // A Z-up mesh (front −y): the same motion about its own up axis is still a yaw.
    const Eigen::Matrix3d A = solve::head_axes('z');
    Eigen::Isometry3d zpose = rest;
    zpose.rotate(Eigen::AngleAxisd(yaw, A.col(1)));
    const solve::HeadMotion z = solve::head_motion(rest, zpose, A);
    EXPECT_NEAR(z.ypr_rad.x(), yaw, 1e-12);
    EXPECT_NEAR(z.ypr_rad.y(), 0, 1e-12);
    EXPECT_NEAR(z.ypr_rad.z(), 0, 1e-12);
}

// ---- `mofrag solve` end to end -------------------------------------------------------------

// A take of the small rig in a Z-up capture space with a turning head, known weights held in
// stretches, its binding (the true one: markers on their vertices, band at rest) on disk.
struct SmallTake {
    SmallRig r;
    fs::path take, binding;
    std::vector<std::array<float, kArkitShapeCount>> truth;
    std::vector<double> yaw;
};

SmallTake small_take(const std::string& tag) {
    SmallTake s;
    s.r = small_rig(tag);
    const solve::Rig rig = solve::read_rig(s.r.dir);
    Positions band;
    const deform::FaceBinding fb = small_binding(rig, &band);
    bind::Binding b;
    b.mesh = s.r.dir / "neutral.obj";
    b.mesh_units_mm = 1;
    b.up_axis = 'y';
    b.take = "small.c3d";
    b.neutral_frame = 0;
    for (int k = 0; k < kSmallMarkers; ++k) {
        bind::BoundMarker m;
        m.name = "M" + std::to_string(k);
        m.vertex = vertex_of(k);
        m.head = m.surface = rig.neutral.V.row(m.vertex).transpose();
        b.markers.push_back(m);
    }
    for (int j = 0; j < 4; ++j) b.jig.push_back({"HB" + std::to_string(j), band.row(j).transpose()});
    s.binding = s.r.dir / "small.binding.json";
    bind::write_binding(s.binding, b);
    Take take;
    std::vector<MarkerInfo> info;
    for (int k = 0; k < kSmallMarkers; ++k) info.push_back({"M" + std::to_string(k), MarkerGroup::Other, std::nullopt});
    for (int j = 0; j < 4; ++j) info.push_back({"HB" + std::to_string(j), MarkerGroup::Other, std::nullopt});
    take.layout = MarkerLayout(info);
    take.rate_hz = 60;
    take.first_frame = 1;
    const std::vector<std::array<float, kArkitShapeCount>> stretch = {
        {}, weights_of({{"JawOpen", 0.5f}}), weights_of({{"MouthSmileLeft", 0.7f}, {"MouthSmileRight", 0.6f}}),
        weights_of({{"CheekPuff", 0.8f}, {"BrowDownLeft", 0.3f}})};
    for (int k = 0; k < 160; ++k) {
        const auto& w = stretch[static_cast<size_t>(k / 40)];
        const double yaw = 0.3 * std::sin(k / 25.0);
        Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
        T.translate(Eigen::Vector3d(700, 300, 1400));
        T.rotate(Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitX()));
        T.rotate(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitY()));
        const Eigen::MatrixX3d V = solve::posed_rig(rig, w);
        MarkerFrame f(take.layout.size());
        f.index = take.first_frame + k;
        f.source_time_s = f.receive_time_s = k / take.rate_hz;
        for (int m = 0; m < kSmallMarkers; ++m) f.set(m, T * Eigen::Vector3d(V.row(vertex_of(m)).transpose()));
        for (int j = 0; j < 4; ++j) f.set(kSmallMarkers + j, T * Eigen::Vector3d(band.row(j).transpose()));
        take.frames.push_back(f);
        s.truth.push_back(w);
        s.yaw.push_back(yaw);
    }
    s.take = s.r.dir / "small.c3d";
    replay::write_take(s.take, take);
    return s;
}

/// Packets decoded in the test (value arrays, one per frame) hold the take's weights (within
/// 0.02, once the temporal pull has settled after each step) and its yaw relative to frame 0.
void expect_known_weights(const std::vector<std::array<float, kLiveLinkValueCount>>& got, const SmallTake& s) {
    double worst = 0, worst_yaw = 0;
    for (size_t k = 0; k < got.size() && k < s.truth.size(); ++k) {
        if (k % 40 < 5) continue;
        for (int sh = 0; sh < kArkitShapeCount; ++sh)
            worst = std::max(worst, static_cast<double>(std::abs(got[k][static_cast<size_t>(sh)] - s.truth[k][static_cast<size_t>(sh)])));
        worst_yaw = std::max(worst_yaw, std::abs(static_cast<double>(got[k][52]) - (s.yaw[k] - s.yaw[0])));
    }
    EXPECT_LT(worst, 0.02);
    EXPECT_LT(worst_yaw, 1e-3);
}

TEST(SolveCli, WritesLiveLinkCsvWithTheKnownWeightsAndHeadYaw) {
    const SmallTake s = small_take("cli_csv");
    const fs::path out = s.r.dir / "w.csv";
    const auto res = test::run_command(test::mofrag_binary().string() + " solve " + s.take.string() + " --binding " +
                                       s.binding.string() + " --rig " + s.r.dir.string() + " --out " + out.string() +
                                       " --json");
    ASSERT_EQ(res.exit_code, 0) << res.err;
    const auto j = nlohmann::json::parse(res.out);
    EXPECT_EQ(j.at("frames").get<int>(), 160);
    EXPECT_EQ(j.at("active_shapes").size(), 7u);
    EXPECT_GT(j.at("mean_solve_us").get<double>(), 0);
    const std::vector<FaceWeights> w = replay::read_live_link_csv(out, 60);
    ASSERT_EQ(w.size(), 160u);
    double worst = 0, worst_yaw = 0;
    for (size_t k = 0; k < w.size(); ++k) {
        if (k % 40 < 5) continue;  // the temporal pull: a few frames to settle after a step
        for (int sh = 0; sh < kArkitShapeCount; ++sh)
            worst = std::max(worst, static_cast<double>(std::abs(w[k].shapes[static_cast<size_t>(sh)] -
                                                                 s.truth[k][static_cast<size_t>(sh)])));
        worst_yaw = std::max(worst_yaw, std::abs(w[k].head_ypr_rad.x() - s.yaw[k]));
    }
    EXPECT_LT(worst, 0.02);
    EXPECT_LT(worst_yaw, 1e-3);
}

TEST(SolveCli, WritesJsonAndSaysWhatIsWrong) {
    const SmallTake s = small_take("cli_json");
    const std::string base = test::mofrag_binary().string() + " solve " + s.take.string() + " --binding " +
                             s.binding.string() + " --rig ";
    const fs::path out = s.r.dir / "w.json";
    auto res = test::run_command(base + s.r.dir.string() + " --out " + out.string());
    ASSERT_EQ(res.exit_code, 0) << res.err;
    EXPECT_NE(res.out.find("160 frames at 60 Hz"), std::string::npos) << res.out;
    std::ifstream in(out);
    const auto j = nlohmann::json::parse(in);
    EXPECT_EQ(j.at("rate_hz").get<double>(), 60);
    EXPECT_EQ(j.at("shapes").size(), 52u);
    ASSERT_EQ(j.at("frames").size(), 160u);
    EXPECT_NEAR(j["frames"][60]["weights"][*arkit_shape_index("JawOpen")].get<double>(), 0.5, 0.02);
    // A file type it does not write: a usage error.
    res = test::run_command(base + s.r.dir.string() + " --out " + (s.r.dir / "w.txt").string());
    EXPECT_EQ(res.exit_code, 2);
    EXPECT_NE(res.err.find("mofrag: --out must be a .csv"), std::string::npos) << res.err;
    // A rig folder without a neutral: one line, exit 1.
    const fs::path bad = test::temp_dir("cli_bad_rig");
    fs::copy_file(s.r.dir / "jawOpen.obj", bad / "jawOpen.obj");
    res = test::run_command(base + bad.string() + " --out " + out.string());
    EXPECT_EQ(res.exit_code, 1);
    EXPECT_NE(res.err.find("no neutral mesh"), std::string::npos) << res.err;
    EXPECT_EQ(std::count(res.err.begin(), res.err.end(), '\n'), 1) << res.err;
}

}  // namespace
}  // namespace mofrag

namespace mofrag {
namespace {

// `mofrag puppet`: the small take served as a live Vicon feed over TCP, solved frame by frame
// and sent as Live Link Face packets to a UDP receiver written here (--frames: as many as the
// take has; a live puppet otherwise runs on through feed drops); the weights the receiver
// reads are the take's known ones (the last 61 big-endian floats of each packet: 52 shapes,
// then head yaw, pitch, roll, then the eyes).
TEST(PuppetCli, ServedTakeArrivesAsLiveLinkPacketsWithTheKnownWeights) {
    const SmallTake s = small_take("puppet");
    test::ServedTake server(s.take);
    ASSERT_GT(server.port, 0);
    test::UdpReceiver rx;
    const fs::path out = s.r.dir / "puppet.json";
    const std::string cmd = test::mofrag_binary().string() + " puppet --feed " + server.feed() + " --binding " +
                            s.binding.string() + " --rig " + s.r.dir.string() + " --live-link 127.0.0.1:" +
                            std::to_string(rx.port()) + " --frames " +
                            std::to_string(s.truth.size()) + " --json > " + out.string() + " 2> " + out.string() + ".err &";
    test::run_command(cmd);
    std::vector<std::array<float, kLiveLinkValueCount>> got;
    while (auto p = rx.receive(8000)) {
        ASSERT_GE(p->size(), 245u);
        std::array<float, kLiveLinkValueCount> v{};
        const std::uint8_t* b = p->data() + p->size() - 4 * kLiveLinkValueCount;
        ASSERT_EQ(b[-1], kLiveLinkValueCount);  // the count byte before the values
        for (int i = 0; i < kLiveLinkValueCount; ++i) {
            const std::uint32_t u = (std::uint32_t{b[4 * i]} << 24) | (std::uint32_t{b[4 * i + 1]} << 16) |
                                    (std::uint32_t{b[4 * i + 2]} << 8) | std::uint32_t{b[4 * i + 3]};
            std::memcpy(&v[static_cast<size_t>(i)], &u, 4);
        }
        got.push_back(v);
        if (got.size() == s.truth.size()) break;
    }
    // The summary is written when the feed has ended.
    for (int i = 0; i < 100 && test::read_file(out).find('}') == std::string::npos; ++i)
        std::this_thread::sleep_for(std::chrono::milliseconds(100));
    const auto j = nlohmann::json::parse(test::read_file(out));
    EXPECT_EQ(j.at("end"), "stopped") << test::read_file(out.string() + ".err");
    EXPECT_EQ(j.at("outputs")[0].at("errors"), 0);
    ASSERT_EQ(got.size(), s.truth.size()) << test::read_file(out.string() + ".err");
    EXPECT_EQ(j.at("frames").get<size_t>(), s.truth.size());
    // Every frame in order: the packets are the take's frames one for one.
    expect_known_weights(got, s);
}

// The monitor drives the character: `view --feed` with --live-link solves every frame of
// the engine the window shows onto the rig and sends it, as `puppet` does. The window runs
// on a private X display; the packets are decoded here, without the code under test.
TEST(PuppetCli, ViewFeedSendsLiveLinkPacketsWithTheKnownWeights) {
    MOFRAG_DISPLAY_OR_SKIP();
    const SmallTake s = small_take("view_puppet");
    test::ServedTake server(s.take);
    ASSERT_GT(server.port, 0);
    test::UdpReceiver rx;
    const fs::path err = s.r.dir / "view.err";
    const auto r = test::run_command("timeout 60 " + test::mofrag_binary().string() + " view --feed " + server.feed() +
                                     " --binding " + s.binding.string() + " --rig " + s.r.dir.string() +
                                     " --live-link 127.0.0.1:" + std::to_string(rx.port()) +
                                     " --size 320x240 --json > /dev/null 2> " + err.string() + " & echo $!");
    const int pid = std::atoi(r.out.c_str());
    ASSERT_GT(pid, 0);
    std::vector<std::array<float, kLiveLinkValueCount>> got;
    while (auto p = rx.receive(15000)) {
        ASSERT_GE(p->size(), 245u);
        std::array<float, kLiveLinkValueCount> v{};
        const std::uint8_t* b = p->data() + p->size() - 4 * kLiveLinkValueCount;
        ASSERT_EQ(b[-1], kLiveLinkValueCount);
        for (int i = 0; i < kLiveLinkValueCount; ++i) {
            const std::uint32_t u = (std::uint32_t{b[4 * i]} << 24) | (std::uint32_t{b[4 * i + 1]} << 16) |
                                    (std::uint32_t{b[4 * i + 2]} << 8) | std::uint32_t{b[4 * i + 3]};
            std::memcpy(&v[static_cast<size_t>(i)], &u, 4);
        }
        got.push_back(v);
        if (got.size() == s.truth.size()) break;
    }
    kill(pid, SIGTERM);
    ASSERT_EQ(got.size(), s.truth.size()) << test::read_file(err);
    // Every served frame in order, one packet each, with the weights it was made of.
    expect_known_weights(got, s);
}

// A feed nobody serves: one line naming it, exit 1 within the feed timeout.
TEST(PuppetCli, DeadFeedIsOneLine) {
    const SmallTake s = small_take("puppet_dead");
    const auto r = test::run_command(test::mofrag_binary().string() + " puppet --feed 127.0.0.1:1 --feed-timeout 1 --binding " +
                                     s.binding.string() + " --rig " + s.r.dir.string() + " --osc 127.0.0.1:9");
    EXPECT_EQ(r.exit_code, 1) << r.err;
    EXPECT_NE(r.err.find("127.0.0.1:1"), std::string::npos) << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
}

}  // namespace
}  // namespace mofrag
