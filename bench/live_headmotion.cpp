// The online cleaning chain under real head motion, with known truth: the built-in actor's
// face carried by the real facial take's head trajectory (1×, 1.5×, 2×), seeded camera noise
// and each fault alone and all together; then the chain on the real take itself, compared
// with the offline `clean --stabilize`. Prints one JSON object; with --gate exits 1 when a
// goal is missed (face error p99 ≤ 0.5 mm at 1×, ≤ 1 mm at 2×, max ≤ 2 mm; no good sample
// rejected; no faulty sample passed; no lag). Chain time is reported, never gated.
//
//   bench_live_headmotion [FILE.c3d] [--frames N] [--seeds K] [--gate] [--real-only]
#include <cstdio>
#include <cstring>
#include <iostream>
#include <nlohmann/json.hpp>

#include "bench/live_headmotion_eval.h"
#include "replay/c3d.h"

using namespace mofrag;

int main(int argc, char** argv) {
    std::string path = std::string(MOFRAG_DEFAULT_SHARED_DATA) + "/c3d/sample_29__Facial-Sing.c3d";
    if (const char* env = std::getenv("MOFRAG_SHARED_DATA")) path = std::string(env) + "/c3d/sample_29__Facial-Sing.c3d";
    int frames = 2800, seeds = 3;
    bool gate = false, real_only = false;
    for (int i = 1; i < argc; ++i) {
        if (!std::strcmp(argv[i], "--frames") && i + 1 < argc) frames = std::atoi(argv[++i]);
        else if (!std::strcmp(argv[i], "--seeds") && i + 1 < argc) seeds = std::atoi(argv[++i]);
        else if (!std::strcmp(argv[i], "--gate")) gate = true;
        else if (!std::strcmp(argv[i], "--real-only")) real_only = true;
        else path = argv[i];
    }
    Take take;
    try {
        take = replay::read_c3d(path);
    } catch (const std::exception& e) {
        std::fprintf(stderr, "bench_live_headmotion: %s\n", e.what());
        return 2;
    }
    nlohmann::json out;
    const clean::PipelineOptions po;
    const headmotion::RealTakeResult rt = headmotion::real_take(take, po);
    out["real_take"] = {{"file", path},
                        {"frames", rt.frames},
                        {"valid_samples", rt.valid_samples},
                        {"rejected", rt.rejected},
                        {"rejected_share", rt.valid_samples > 0 ? static_cast<double>(rt.rejected) / static_cast<double>(rt.valid_samples) : 0},
                        {"frames_all_lost", rt.frames_all_lost},
                        {"band_p99_mm", rt.band_p99_mm},
                        {"band_max_mm", rt.band_max_mm},
                        {"band_root1_4_p99_mm", rt.band4_p99_mm},
                        {"band_root1_4_max_mm", rt.band4_max_mm},
                        {"face_jump_max_mm", rt.face_jump_max_mm},
                        {"live_vs_offline_p99_mm", rt.live_offline_p99_mm},
                        {"live_vs_offline_aligned_p99_mm", rt.live_offline_aligned_p99_mm},
                        {"live_vs_offline_max_mm", rt.live_offline_max_mm},
                        {"chain_us_per_frame", rt.chain_us_per_frame}};
    bool ok = true;
    if (!real_only) {
        Eigen::Vector3d centroid;
        const std::vector<Eigen::Isometry3d> poses = headmotion::real_head_trajectory(take, &centroid);
        std::vector<headmotion::Faults> faults(6);
        faults[1].occlusion = true;
        faults[2].dropped = true;
        faults[3].swaps = true;
        faults[4].ghosts = true;
        faults[5] = {true, true, true, true};
        for (double speed : {1.0, 1.5, 2.0})
            for (const auto& fa : faults) {
                headmotion::CaseResult agg;
                std::vector<double> p99, mx;
                for (int s = 0; s < seeds; ++s) {
                    headmotion::CaseSpec spec;
                    spec.speed = speed;
                    spec.faults = fa;
                    spec.frames = std::min(frames, static_cast<int>(static_cast<double>(poses.size()) / speed) - 1);
                    spec.seed = static_cast<std::uint64_t>(101 + s);
                    const headmotion::CaseResult r = headmotion::run_case(spec, poses, centroid, po);
                    agg.face_mean_mm += r.face_mean_mm / seeds;
                    agg.face_p99_mm = std::max(agg.face_p99_mm, r.face_p99_mm);
                    agg.face_max_mm = std::max(agg.face_max_mm, r.face_max_mm);
                    agg.predicted_p99_mm = std::max(agg.predicted_p99_mm, r.predicted_p99_mm);
                    agg.good_samples += r.good_samples;
                    agg.good_rejected += r.good_rejected;
                    agg.faulty_samples += r.faulty_samples;
                    agg.faulty_passed += r.faulty_passed;
                    agg.swaps_counted += r.swaps_counted;
                    agg.ghosts_counted += r.ghosts_counted;
                    agg.band_outliers_counted += r.band_outliers_counted;
                    agg.latency_frames = std::max(agg.latency_frames, r.latency_frames);
                    agg.chain_us_per_frame += r.chain_us_per_frame / seeds;
                    agg.markers = r.markers;
                }
                out["cases"].push_back({{"speed", speed},
                                        {"faults", fa.name()},
                                        {"face_mean_mm", agg.face_mean_mm},
                                        {"face_p99_mm", agg.face_p99_mm},
                                        {"face_max_mm", agg.face_max_mm},
                                        {"predicted_p99_mm", agg.predicted_p99_mm},
                                        {"good_samples", agg.good_samples},
                                        {"good_rejected", agg.good_rejected},
                                        {"faulty_samples", agg.faulty_samples},
                                        {"faulty_passed", agg.faulty_passed},
                                        {"swaps_counted", agg.swaps_counted},
                                        {"ghosts_counted", agg.ghosts_counted},
                                        {"band_outliers_counted", agg.band_outliers_counted},
                                        {"latency_frames", agg.latency_frames},
                                        {"markers", agg.markers},
                                        {"chain_us_per_frame", agg.chain_us_per_frame}});
                const double p99_goal = speed <= 1.0 ? 0.5 : 1.0;
                ok = ok && agg.face_p99_mm <= p99_goal && agg.face_max_mm <= 2.0 && agg.good_rejected == 0 &&
                     agg.faulty_passed == 0 && agg.latency_frames == 0;
            }
    }
    out["gate_passed"] = ok;
    std::cout << out.dump(2) << '\n';
    return gate && !ok ? 1 : 0;
}
