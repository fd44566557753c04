// The face stage on layouts it was not tuned on, and its smoothness on the real take.
// FaceLayouts: the broad benchmark (bench/deform_layouts.h, as bench_deform_layouts runs it):
// seeded random layouts on the ICT FaceKit and the procedural rig driven through live::Face by
// ARKit expressions and speech, against the true shapes. FacePops: the real facial take bound
// to the ICT FaceKit by `mofrag bind`, every frame through the live path as `mofrag deform
// --binding` runs it: the frames where, in head space, a vertex moves more than 3 × the
// largest marker step + 1 mm.
#include <gtest/gtest.h>

#include <cstdio>

#include "bench/deform_layouts.h"
#include "live/faces.h"
#include "live/offline.h"
#include "replay/c3d.h"
#include "tests/live/real_take.h"
#include "tests/support/test_support.h"

namespace mofrag {
namespace {

struct Gate {
    double face_mean_mm, lip_mean_mm, max_mm;  // every layout, BIDs
    int pop_frames;                            // all layouts together, BIDs
};

// Every layout: BIDs within the gate and never worse than RBF on the face or the lips; the
// frames with a pop over all layouts at most the gate's.
void check_subject(const bench::Subject& s, int layouts, std::uint32_t seed, const Gate& gate) {
    const auto specs = bench::layout_specs(layouts, seed);
    // Shorter than the benchmark's take (3-frame ramps, 45 frames of speech) to keep CI short.
    const bench::WeightSequence take = bench::expression_sequence(s.rig, 3, 45);
    deform::DeformOptions o;
    o.threads = 2;
    int pops = 0;
    for (size_t k = 0; k < specs.size(); ++k) {
        const bench::BenchLayout L = bench::random_layout(s, specs[k]);
        const bench::LayoutResult b = bench::evaluate(s, L, deform::Method::Bids, o, take);
        const bench::LayoutResult r = bench::evaluate(s, L, deform::Method::Rbf, o, take);
        std::printf("%s %zu (%zu markers, %d per lip, jaw line %d, head band %d, off skin %.0f mm): bids face %.3f lips %.3f "
                    "p99 %.2f max %.2f pops %d (worst %.2f mm) | rbf face %.3f lips %.3f max %.2f\n",
                    s.name.c_str(), k, L.vertex.size(), specs[k].per_lip, specs[k].jaw_line, specs[k].head_band,
                    specs[k].off_skin_mm, b.face_mean_mm, b.lip_mean_mm, b.p99_mm, b.max_mm, b.pop_frames, b.worst_jump_mm,
                    r.face_mean_mm, r.lip_mean_mm, r.max_mm);
        EXPECT_LE(b.face_mean_mm, gate.face_mean_mm) << s.name << " layout " << k;
        EXPECT_LE(b.lip_mean_mm, gate.lip_mean_mm) << s.name << " layout " << k;
        EXPECT_LE(b.max_mm, gate.max_mm) << s.name << " layout " << k;
        EXPECT_LE(b.face_mean_mm, r.face_mean_mm) << s.name << " layout " << k;
        EXPECT_LE(b.lip_mean_mm, r.lip_mean_mm) << s.name << " layout " << k;
        pops += b.pop_frames;
    }
    std::printf("%s: %d frames with a pop over %d layouts of %zu frames\n", s.name.c_str(), pops, layouts, take.size());
    EXPECT_LE(pops, gate.pop_frames);
}

TEST(FaceLayouts, IctFaceKitRandomLayoutsWithinTheGate) {
    MOFRAG_SHARED_DATA_OR_SKIP(ict, "meshes/ict-facekit/generic_neutral_mesh.obj");
    const bench::Subject s = bench::ict_subject(ict.parent_path());
    // Measured: face 0.37-0.73 mm, lips 0.59-1.47, max 13.7-35.5 (the chin's underside at
    // jawOpen 1 and, without jaw-line markers, the jaw line), 13 frames with a pop (on 4
    // layouts: the no-head-band ones' rigid fall-off swings the neck). With unfolding on (the
    // default before) the full benchmark had 185 such frames, 29 with it off.
    check_subject(s, 20, 20261225u, {0.80, 1.55, 38.0, 13});
}

TEST(FaceLayouts, ProceduralRigRandomLayoutsWithinTheGate) {
    const bench::Subject s = bench::procedural_subject();
    // Measured: face 0.40-0.50 mm, lips 0.43-0.72, max 18-26, no pops.
    check_subject(s, 4, 7u, {0.55, 0.80, 28.0, 0});
}

// The real take bound with `mofrag bind`'s defaults, every frame through the engine as
// `mofrag deform --binding` sets it up (bench::take_pops).
TEST(FacePops, RealTakeOnTheIctFaceKitPopsInAtMost13Frames) {
    MOFRAG_SHARED_DATA_OR_SKIP(take_path, "c3d/sample_29__Facial-Sing.c3d");
    MOFRAG_SHARED_DATA_OR_SKIP(mesh_path, "meshes/ict-facekit/generic_neutral_mesh.obj");
    auto bound = test::bind_real_take(take_path, mesh_path, "pops_real");
    ASSERT_TRUE(bound.face) << bound.error;
    const auto face = bound.face;
    const Take take = std::move(bound.take);
    deform::DeformOptions o;
    o.threads = 2;
    const bench::TakePops p = bench::take_pops(face, take, deform::Method::Bids, o);
    std::printf("real take, %d frames: %d with a vertex moving more than 3 x the largest marker step + 1 mm; worst at "
                "frame %d, vertex %d: %.2f mm while the markers moved %.2f mm\n",
                p.frames, p.over, p.worst_frame, p.worst_vertex, p.worst_jump_mm, p.worst_step_mm);
    RecordProperty("pop_frames", p.over);
    EXPECT_GT(p.frames, 2900);
    // With unfolding on (the default before) 258 frames popped, the worst a 13.3 mm jump of
    // vertex 3932 (beside the nose) at frame 1810 while the markers moved 0.48 mm. Unfolding
    // off: 13, all at the lower lids (y 40-47 mm), the worst 5.4 mm at frame 1795 for 0.60 mm.
    EXPECT_LE(p.over, 13);
}
}  // namespace
}  // namespace mofrag
