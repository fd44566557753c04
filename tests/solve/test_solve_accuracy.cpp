#include <gtest/gtest.h>

#include <cstdio>

#include "tests/solve/solve_eval.h"
#include "tests/support/test_support.h"

namespace mofrag {
namespace {

// Three seeded layouts (the bench runs more and prints the full table): weight RMSE over all
// of the rig's shapes ≤ 0.05, the re-posed rig at most 1.2 × BIDs' mesh error through the
// same binding, head angles within a degree of the truth on average (the band's own noise).
// The takes are bound through the binding the truth gives (markers on their true vertices):
// bind::bind_take does not find the band on every random layout (skin markers that the
// curves leave still are as rigid as the band), which is bind's matter, not the solver's.
TEST(SolveAccuracy, KnownWeightCurvesThroughRandomLayouts) {
    MOFRAG_SHARED_DATA_OR_SKIP(ict, "meshes/ict-facekit");
    const auto rig_ptr = std::make_shared<const solve::Rig>(solve::read_rig(ict, 10));
    const solve::Rig& rig = *rig_ptr;
    const Mesh neutral_cm = replay::read_obj(ict / "generic_neutral_mesh.obj");
    const auto landmarks = test::ict_landmarks(ict);
    for (std::uint64_t seed : {1u, 2u, 3u}) {
        const test::SolveCase c = test::solve_case(rig, landmarks, seed, 120);
        const auto dir = test::temp_dir("solve_acc");
        const test::CaseScore s = test::score_case(ict, neutral_cm, rig_ptr, c, dir);
        std::printf("[solve] seed %llu: %d markers (%d on the lips), %zu band, noise %.2f mm: weight RMSE all %.4f, "
                    "animated %.4f; mesh rig %.3f mm vs BIDs %.3f mm (%.2f); head %.2f deg mean, %.2f max; %.1f us/frame; "
                    "bind %.1f s, solve %.1f s, BIDs %.1f s\n",
                    static_cast<unsigned long long>(seed), c.skin, c.lips, c.band_mm.size(), c.noise_mm, s.rmse_all,
                    s.rmse_animated, s.rig_mesh_mm, s.bids_mesh_mm, s.rig_mesh_mm / s.bids_mesh_mm,
                    s.head_ypr_mean_rad * 180 / M_PI, s.head_ypr_max_rad * 180 / M_PI, s.mean_solve_us, s.bind_s, s.solve_s, s.bids_s);
        EXPECT_LE(s.rmse_all, 0.05) << "seed " << seed;
        EXPECT_LE(s.rig_mesh_mm, 1.2 * s.bids_mesh_mm) << "seed " << seed;
        EXPECT_LE(s.head_ypr_mean_rad, M_PI / 180) << "seed " << seed;  // the band's noise: ~0.3–0.6°
        EXPECT_EQ(s.markers, c.skin);
    }
}

}  // namespace
}  // namespace mofrag
