// The mouth's inside, the jaw line and the head beyond the control surface on the ICT FaceKit bound to the real facial take: the
// binding's own markers (its 33 skin markers on their bound vertices) moved by the ICT's
// jawOpen shape drive the face, and the result is compared with the jawOpen mesh itself.
// The mouth socket (ICT vertices 11248..13293) follows the teeth in the truth: its lower half
// drops with the jaw, its upper half stays with the head. The jaw line (face-area skin below
// the mouth corners, beyond the control surface's edge) drops with the jaw too.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <string>
#include <vector>

#include "live/face.h"
#include "live/faces.h"
#include "live/offline.h"
#include "replay/c3d.h"
#include "replay/obj.h"
#include "replay/pc2.h"
#include "tests/support/test_support.h"

namespace mofrag {
namespace {

namespace fs = std::filesystem;

constexpr int kSocketFirst = 11248, kSocketLast = 13293;  // ICT FaceKit README: the mouth socket

bool in_socket(int v) { return v >= kSocketFirst && v <= kSocketLast; }

// Face-area skin (vertices 0..9408) below the mouth corners and outside the chin: the jaw line
// from the chin to below the ear (rest, mm).
bool on_jaw_line(const Eigen::MatrixX3d& V, int v) { return v <= 9408 && V(v, 1) < -45 && std::abs(V(v, 0)) > 30; }

struct Binding {
    fs::path dir, file;
    std::shared_ptr<const deform::FaceBinding> face;
};

const Binding& real_take_binding(const fs::path& take, const fs::path& mesh) {
    static Binding b = [&] {
        Binding r;
        r.dir = test::temp_dir("face_mouth");
        r.file = r.dir / "b.json";
        const auto bind = test::run_command(test::mofrag_binary().string() + " bind --mesh " + mesh.string() +
                                            " --markers " + take.string() + " --out " + r.file.string());
        EXPECT_EQ(bind.exit_code, 0) << bind.err;
        r.face = live::load_face("none", std::nullopt, std::nullopt, r.file);
        return r;
    }();
    return b;
}

// Every `step`-th frame of the real take from `from_s` seconds on (to its end, or to `to_s`),
// written as NAME.c3d beside the binding and deformed through it (`mofrag deform --binding`'s
// job): the point cache's frames, one per frame taken.
std::vector<Eigen::MatrixX3d> deform_some(const Binding& b, const fs::path& take_path, const std::string& name,
                                          int step, double from_s = 0, double to_s = 1e9) {
    replay::C3dReadOptions ro;
    ro.warn = [](const std::string&) {};
    const Take take = replay::read_c3d(take_path, ro);
    EXPECT_GT(take.rate_hz, 0);
    Take some = take;
    some.frames.clear();
    for (size_t k = static_cast<size_t>(from_s * take.rate_hz); k < take.frames.size() && k <= to_s * take.rate_hz;
         k += static_cast<size_t>(step))
        some.frames.push_back(take.frames[k]);
    replay::write_c3d(b.dir / (name + ".c3d"), some);
    live::DeformJob job;
    job.binding = b.file;
    job.markers = b.dir / (name + ".c3d");
    job.out = b.dir / (name + ".pc2");
    job.unfold = true;  // (off by default) the mouth was measured with the jaw line's folds relaxed
    live::deform_take(job);
    std::vector<Eigen::MatrixX3d> frames = replay::read_pc2(job.out);
    EXPECT_EQ(frames.size(), some.frames.size());
    return frames;
}

// Unit normal of triangle t of F over V.
Eigen::Vector3d normal(const Eigen::MatrixX3d& V, const Eigen::MatrixX3i& F, Eigen::Index t) {
    const Eigen::Vector3d a = V.row(F(t, 0)), b = V.row(F(t, 1)), c = V.row(F(t, 2));
    return (b - a).cross(c - a).normalized();
}

struct Errors {
    double socket = 0, jaw_line = 0, face = 0;  // mean vertex error, mm
    double socket_stretch = 0;                  // 99th percentile of socket edge length / true length
    int jaw_creases = 0;                        // jaw-line edges bent 20° more than in the truth
};

Errors against_truth(const Eigen::MatrixX3d& rest, const Eigen::MatrixX3i& F, const Eigen::MatrixX3d& V,
                     const Eigen::MatrixX3d& truth) {
    Errors e;
    int ns = 0, nj = 0, nf = 0;
    for (int v = 0; v < rest.rows(); ++v) {
        const double d = (V.row(v) - truth.row(v)).norm();
        if (in_socket(v)) e.socket += d, ++ns;
        if (on_jaw_line(rest, v)) e.jaw_line += d, ++nj;
        if (v <= 6705) e.face += d, ++nf;
    }
    e.socket /= ns;
    e.jaw_line /= nj;
    e.face /= nf;
    std::vector<double> ratio;
    for (Eigen::Index t = 0; t < F.rows(); ++t)
        for (int k = 0; k < 3; ++k) {
            const int a = F(t, k), b = F(t, (k + 1) % 3);
            if (!in_socket(a) || !in_socket(b)) continue;
            ratio.push_back((V.row(a) - V.row(b)).norm() / std::max(1e-9, (truth.row(a) - truth.row(b)).norm()));
        }
    std::sort(ratio.begin(), ratio.end());
    e.socket_stretch = ratio[ratio.size() * 99 / 100];
    // Edges between two jaw-line triangles, by their corners.
    std::map<std::pair<int, int>, std::vector<Eigen::Index>> edges;
    for (Eigen::Index t = 0; t < F.rows(); ++t) {
        if (!on_jaw_line(rest, F(t, 0)) || !on_jaw_line(rest, F(t, 1)) || !on_jaw_line(rest, F(t, 2))) continue;
        for (int k = 0; k < 3; ++k) {
            const int a = F(t, k), c = F(t, (k + 1) % 3);
            edges[{std::min(a, c), std::max(a, c)}].push_back(t);
        }
    }
    auto bend = [&](const Eigen::MatrixX3d& X, Eigen::Index s, Eigen::Index t) {
        return std::acos(std::clamp(normal(X, F, s).dot(normal(X, F, t)), -1.0, 1.0)) * 180 / M_PI;
    };
    for (const auto& [edge, ts] : edges)
        if (ts.size() == 2 && bend(V, ts[0], ts[1]) > bend(truth, ts[0], ts[1]) + 20) ++e.jaw_creases;
    return e;
}

TEST(FaceMouth, JawOpenOnTheIctFaceKitFollowsTheTrueMouthAndJawLine) {
    MOFRAG_SHARED_DATA_OR_SKIP(take_path, "c3d/sample_29__Facial-Sing.c3d");
    MOFRAG_SHARED_DATA_OR_SKIP(ict, "meshes/ict-facekit");
    const Binding& b = real_take_binding(take_path, ict / "generic_neutral_mesh.obj");
    ASSERT_TRUE(b.face);
    // The binding's markers in mesh space, on their vertices: no warp.
    auto face = std::make_shared<deform::FaceBinding>(*b.face);
    face->warp = nullptr;
    const Mesh& mesh = *face->mesh;
    Eigen::MatrixX3d open = replay::read_obj(ict / "jawOpen.obj").V * 10.0;
    ASSERT_EQ(open.rows(), mesh.V.rows());
    MarkerLayout layout = face->face;
    for (int k = 0; k < face->jig.size(); ++k) layout.add(face->jig[k]);
    // Unfolding on (off by default): the jaw line's creases below were measured with it; with it
    // off, at jawOpen 1, 71 edges crease (jaw line 3.95 mm).
    deform::DeformOptions unfolded;
    unfolded.unfold = true;
    live::Face live(face, layout, deform::Method::Bids, unfolded);
    EXPECT_GT(live.mouth_inside_vertices().size(), 1000u);
    int socket_inside = 0, face_inside = 0;
    for (int v : live.mouth_inside_vertices()) socket_inside += in_socket(v), face_inside += v <= 6705;
    Errors e[2];
    double teeth[2] = {0, 0};
    for (int i = 0; i < 2; ++i) {
        const double w = i == 0 ? 0.5 : 1.0;
        const Eigen::MatrixX3d truth = mesh.V + w * (open - mesh.V);
        MarkerFrame f(layout.size());
        for (int k = 0; k < face->face.size(); ++k) f.set(k, Eigen::Vector3d(truth.row(*face->face[k].vertex).transpose()));
        for (int k = 0; k < face->jig.size(); ++k)
            f.set(face->face.size() + k, Eigen::Vector3d(face->jig_rest.row(k).transpose()));
        live.drive(f);
        e[i] = against_truth(mesh.V, mesh.F, live.vertices(), truth);
        int n = 0;
        for (const auto& part : face->rigid_parts)
            if (part.follows == deform::RigidPart::Follows::jaw)
                for (int v : part.vertices) teeth[i] += (live.vertices().row(v) - truth.row(v)).norm(), ++n;
        teeth[i] /= std::max(1, n);
        std::printf("jawOpen %.1f: mean error socket %.2f mm, jaw parts %.2f mm, jaw line %.2f mm, face area %.3f mm; socket "
                    "edges 99th percentile %.2f x true length; jaw-line edges bent 20 deg more than true %d\n",
                    w, e[i].socket, teeth[i], e[i].jaw_line, e[i].face, e[i].socket_stretch, e[i].jaw_creases);
    }
    int strip_socket = 0;
    for (int v : live.mouth_strip_vertices()) strip_socket += in_socket(v);
    std::printf("mouth inside: %zu vertices, %d of them in the socket, %d in the face area; strip %zu vertices, %d in "
                "the socket\n",
                live.mouth_inside_vertices().size(), socket_inside, face_inside, live.mouth_strip_vertices().size(),
                strip_socket);
    EXPECT_GT(strip_socket, 200);
    // Before the mouth's inside followed the jaw and the head (the skin surface pulled it), at
    // jawOpen 1: socket 3.39 mm, its edges 1.79 x their true length (99th percentile), the jaw
    // parts 6.41 mm from the 3 chin markers alone, the face area 1.605 mm; at 0.5: 1.83 mm and
    // 1.44 x. After: 2.7 mm, 1.63 x, 4.2 mm, 1.59 mm; 1.5 mm and 1.30 x.
    EXPECT_LT(e[1].socket, 3.0);
    EXPECT_LT(e[0].socket, 1.65);
    // With the strip between the lips and the rigid inside relaxed (the lips' parting spread
    // over it): 2.71 mm, 1.58 x, the face area 1.512 mm; 1.45 mm, 1.29 x and 0.788 mm.
    EXPECT_LT(e[1].socket, 2.72);
    EXPECT_LT(e[0].socket, 1.47);
    EXPECT_LT(e[1].socket_stretch, 1.61);
    EXPECT_LT(e[0].socket_stretch, 1.30);
    EXPECT_LT(teeth[1], 5.0);
    // The inside of each lip rides its own lip: it used to take the motion of the upper teeth
    // and lining behind the upper lip (the lower lip's top rose as the mouth opened): the face
    // area 1.512 and 0.788 mm before, 1.114 and 0.604 mm after.
    EXPECT_LT(e[1].face, 1.25);
    EXPECT_LT(e[0].face, 0.68);
    // The jaw line: before the head beyond the control surface was held still (it followed the
    // rigid fit of the nose markers), 4.19 mm and 61 creased edges at jawOpen 1; after, 3.70 mm
    // and 53.
    EXPECT_LT(e[1].jaw_line, 3.9);
    EXPECT_LT(e[1].jaw_creases, 58);
}

// The real take in head space: the ICT's head and neck (vertices 9409..11247), which no
// marker drives, stay with the head. They used to follow the rigid fit of the 4 nose markers,
// and the nose rises with the upper lip as the singer's mouth opens: at 21 s the neck rose
// 15-19 mm while the chin dropped, and the skin creased along the jaw line. Every 20th frame:
// mean displacement 4.22 mm (30.3 mm at worst) before, 0.13 mm (6.8 mm) after.
TEST(FaceMouth, RealTakeHoldsTheHeadAndNeckStillInHeadSpace) {
    MOFRAG_SHARED_DATA_OR_SKIP(take_path, "c3d/sample_29__Facial-Sing.c3d");
    MOFRAG_SHARED_DATA_OR_SKIP(ict, "meshes/ict-facekit");
    const Binding& b = real_take_binding(take_path, ict / "generic_neutral_mesh.obj");
    ASSERT_TRUE(b.face);
    const std::vector<Eigen::MatrixX3d> some = deform_some(b, take_path, "some", 20);
    ASSERT_GT(some.size(), 100u);
    const Eigen::MatrixX3d& rest = b.face->mesh->V;
    double mean = 0, worst = 0;
    int frames = 0;
    for (const auto& V : some) {
        double sum = 0;
        for (int v = 9409; v <= 11247; ++v) {
            const double d = (V.row(v) - rest.row(v)).norm();
            sum += d;
            worst = std::max(worst, d);
        }
        mean += sum / (11247 - 9409 + 1);
        ++frames;
    }
    mean /= frames;
    std::printf("real take, %d frames: head and neck moved %.2f mm on average, %.1f mm at worst\n", frames, mean, worst);
    EXPECT_LT(mean, 1.0);
    EXPECT_LT(worst, 15.0);
}

// The real take as the singer's lips part about 30 mm (20-22 s, every 5th frame): the mouth
// socket's edges against their rest lengths, and the jaw line's edges bent 20° more than at rest.
// The strip of the socket less than 8 mm behind the lips used to follow the deformer alone,
// and where the lip triangles meet at the mouth corners a few of its edges stretched to 12.4
// times their rest length (99th percentile 1.75, 99.9th 2.61, 2.38 in the worst frame). With
// the strip relaxed between the lips and the rigid inside: 3.94 at most, 1.66, 2.32 and 2.21.
// The jaw line is not changed by it (23.0 edges a frame bent 20° more than at rest, 99 at worst).
TEST(FaceMouth, RealTakeSpreadsTheSocketStretchBehindThePartingLips) {
    MOFRAG_SHARED_DATA_OR_SKIP(take_path, "c3d/sample_29__Facial-Sing.c3d");
    MOFRAG_SHARED_DATA_OR_SKIP(ict, "meshes/ict-facekit");
    const Binding& b = real_take_binding(take_path, ict / "generic_neutral_mesh.obj");
    ASSERT_TRUE(b.face);
    const std::vector<Eigen::MatrixX3d> lips = deform_some(b, take_path, "lips", 5, 20, 22);
    ASSERT_GT(lips.size(), 10u);
    const Mesh& mesh = *b.face->mesh;
    const Eigen::MatrixX3d& rest = mesh.V;
    const Eigen::MatrixX3i& F = mesh.F;
    std::vector<std::pair<int, int>> socket_edges;
    std::map<std::pair<int, int>, std::vector<Eigen::Index>> jaw_edges;
    for (Eigen::Index t = 0; t < F.rows(); ++t) {
        const bool socket = in_socket(F(t, 0)) && in_socket(F(t, 1)) && in_socket(F(t, 2));
        const bool jaw = on_jaw_line(rest, F(t, 0)) && on_jaw_line(rest, F(t, 1)) && on_jaw_line(rest, F(t, 2));
        for (int k = 0; k < 3; ++k) {
            const int a = F(t, k), c = F(t, (k + 1) % 3);
            if (socket) socket_edges.emplace_back(a, c);
            if (jaw) jaw_edges[{std::min(a, c), std::max(a, c)}].push_back(t);
        }
    }
    auto bend = [&](const Eigen::MatrixX3d& X, Eigen::Index s, Eigen::Index t) {
        return std::acos(std::clamp(normal(X, F, s).dot(normal(X, F, t)), -1.0, 1.0)) * 180 / M_PI;
    };
    std::vector<double> stretch, frame_stretch;
    double bent = 0, worst_frame_99 = 0;
    int bent_worst = 0, frames = 0;
    for (const auto& V : lips) {
        frame_stretch.clear();
        for (const auto& [a, c] : socket_edges)
            frame_stretch.push_back((V.row(a) - V.row(c)).norm() / std::max(1e-9, (rest.row(a) - rest.row(c)).norm()));
        stretch.insert(stretch.end(), frame_stretch.begin(), frame_stretch.end());
        std::sort(frame_stretch.begin(), frame_stretch.end());
        worst_frame_99 = std::max(worst_frame_99, frame_stretch[frame_stretch.size() * 99 / 100]);
        int n = 0;
        for (const auto& [edge, ts] : jaw_edges)
            if (ts.size() == 2 && bend(V, ts[0], ts[1]) > bend(rest, ts[0], ts[1]) + 20) ++n;
        bent += n;
        bent_worst = std::max(bent_worst, n);
        ++frames;
    }
    bent /= frames;
    std::sort(stretch.begin(), stretch.end());
    auto pct = [&](double q) { return stretch[static_cast<size_t>(q * static_cast<double>(stretch.size() - 1))]; };
    std::printf("real take 20-22 s, %d frames: socket edges / rest, median %.2f, 90th %.2f, 99th %.2f, 99.9th %.2f, "
                "max %.2f; 99th in the worst frame %.2f; jaw-line edges bent 20 deg more than at rest %.1f a frame (%d at worst)\n",
                frames, pct(0.5), pct(0.9), pct(0.99), pct(0.999), stretch.back(), worst_frame_99, bent, bent_worst);
    EXPECT_LT(stretch.back(), 8.0);
    EXPECT_LT(pct(0.99), 1.70);
    EXPECT_LT(pct(0.999), 2.45);
    EXPECT_LT(worst_frame_99, 2.30);
    EXPECT_LT(bent, 25.0);
}

}  // namespace
}  // namespace mofrag
