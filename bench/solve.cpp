// bench_solve: the blendshape solver on takes with known weights (tests/solve/solve_take.h):
// per seeded layout one JSON row (weight RMSE, mesh error of the re-posed rig and of BIDs
// through the same binding, head angle error, cost), then the per-shape RMSE table over all
// layouts, then the cost of one solve per frame with the shapes that have support and with
// every shape of the rig forced in. --gate: exit 1 unless every layout meets RMSE ≤ 0.05
// and rig mesh error ≤ 1.2 × BIDs.
//   bench_solve [--seeds N] [--frames F] [--no-bids] [--bind] [--keep DIR] [--gate]
// --keep: leave each layout's take, binding and solved weights in DIR/seed_N/.
// --bind: bind each take with bind::bind_take (as `mofrag bind`) instead of the binding the
// truth gives.
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <nlohmann/json.hpp>
#include <unistd.h>

#include "bind/binding_file.h"
#include "tests/solve/solve_eval.h"

using namespace mofrag;
namespace fs = std::filesystem;

namespace {

// Mean wall time of Solver::solve over the take's frames in head space (true pose removed), µs.
double solve_cost_us(const solve::Rig& rig, const deform::FaceBinding& face, const test::SolveCase& c,
                     const solve::SolverOptions& o, int* active) {
    solve::Solver solver(rig, face, c.take.layout, o);
    *active = static_cast<int>(solver.active_shapes().size());
    std::vector<MarkerFrame> head;
    for (size_t k = 0; k < c.take.frames.size(); ++k) {
        MarkerFrame f = c.take.frames[k];
        for (int i = 0; i < f.size(); ++i) f.P.row(i) = (c.pose[k].inverse() * Eigen::Vector3d(f.P.row(i).transpose())).transpose();
        head.push_back(std::move(f));
    }
    FaceWeights w;
    const int reps = 20;
    const auto t0 = std::chrono::steady_clock::now();
    for (int r = 0; r < reps; ++r)
        for (size_t k = 0; k < head.size(); ++k) solver.solve(head[k], c.pose[k], &w);
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return 1e6 * s / static_cast<double>(reps * head.size());
}

}  // namespace

int main(int argc, char** argv) {
    int seeds = 8, frames = 240;
    bool bids = true, gate = false, real_bind = false;
    fs::path keep;
    for (int i = 1; i < argc; ++i) {
        if (!std::strcmp(argv[i], "--seeds") && i + 1 < argc) seeds = std::atoi(argv[++i]);
        else if (!std::strcmp(argv[i], "--frames") && i + 1 < argc) frames = std::atoi(argv[++i]);
        else if (!std::strcmp(argv[i], "--no-bids")) bids = false;
        else if (!std::strcmp(argv[i], "--gate")) gate = true;
        else if (!std::strcmp(argv[i], "--bind")) real_bind = true;
        else if (!std::strcmp(argv[i], "--keep") && i + 1 < argc) keep = argv[++i];
        else {
            std::fprintf(stderr, "usage: bench_solve [--seeds N] [--frames F] [--no-bids] [--bind] [--keep DIR] [--gate]\n");
            return 2;
        }
    }
    const char* env = std::getenv("MOFRAG_SHARED_DATA");
    const fs::path ict = fs::path(env ? env : MOFRAG_DEFAULT_SHARED_DATA) / "meshes/ict-facekit";
    if (!fs::exists(ict / "generic_neutral_mesh.obj")) {
        std::fprintf(stderr, "bench_solve: %s: no ICT FaceKit (set MOFRAG_SHARED_DATA)\n", ict.c_str());
        return 2;
    }
    const auto rig_ptr = std::make_shared<const solve::Rig>(solve::read_rig(ict, 10));
    const solve::Rig& rig = *rig_ptr;
    const Mesh neutral_cm = replay::read_obj(ict / "generic_neutral_mesh.obj");
    const auto landmarks = test::ict_landmarks(ict);
    const fs::path dir = fs::temp_directory_path() / ("bench_solve_" + std::to_string(::getpid()));
    fs::create_directories(dir);
    std::array<double, kArkitShapeCount> se{};
    std::array<int, kArkitShapeCount> animated_in{};
    double se_all = 0, se_anim = 0, n_anim = 0, cost = 0, cost_all = 0;
    int n_cases = 0, active = 0, active_all = 0;
    bool pass = true;
    for (int seed = 1; seed <= seeds; ++seed) {
        const test::SolveCase c = test::solve_case(rig, landmarks, static_cast<std::uint64_t>(seed), frames);
        const fs::path here = keep.empty() ? dir : keep / ("seed_" + std::to_string(seed));
        fs::create_directories(here);
        test::CaseScore s;
        try {
            s = test::score_case(ict, neutral_cm, rig_ptr, c, here, bids, real_bind);
        } catch (const std::exception& e) {  // a binding the face cannot be built on: say so, go on
            std::printf("%s\n", nlohmann::json({{"seed", seed}, {"error", e.what()}}).dump().c_str());
            pass = false;
            continue;
        }
        const bind::Binding b = bind::read_binding(here / "case.binding.json");
        const deform::FaceBinding face = bind::face_binding(b, "case.binding.json");
        const double us = solve_cost_us(rig, face, c, {}, &active);
        solve::SolverOptions every;
        every.support_mm = 0;
        const double us_all = solve_cost_us(rig, face, c, every, &active_all);
        cost += us;
        cost_all += us_all;
        const double ratio = bids ? s.rig_mesh_mm / s.bids_mesh_mm : 0;
        nlohmann::json row = {{"seed", seed},
                              {"markers", c.skin},
                              {"lip_markers", c.lips},
                              {"band", c.band_mm.size()},
                              {"noise_mm", c.noise_mm},
                              {"rmse_all", s.rmse_all},
                              {"rmse_animated", s.rmse_animated},
                              {"rig_mesh_mm", s.rig_mesh_mm},
                              {"bids_mesh_mm", s.bids_mesh_mm},
                              {"rig_over_bids", ratio},
                              {"head_ypr_mean_deg", s.head_ypr_mean_rad * 180 / M_PI},
                              {"head_ypr_max_deg", s.head_ypr_max_rad * 180 / M_PI},
                              {"active_shapes", active},
                              {"solve_us", us},
                              {"solve_us_all_shapes", us_all},
                              {"all_shapes", active_all}};
        std::printf("%s\n", row.dump().c_str());
        std::fflush(stdout);
        pass = pass && s.rmse_all <= 0.05 && (!bids || ratio <= 1.2);
        for (int k = 0; k < kArkitShapeCount; ++k) {
            const double e2 = s.shape_rmse[static_cast<size_t>(k)] * s.shape_rmse[static_cast<size_t>(k)];
            se[static_cast<size_t>(k)] += e2;
            if (rig.has(k)) se_all += e2;
        }
        for (int k : s.animated) {
            ++animated_in[static_cast<size_t>(k)];
            se_anim += s.shape_rmse[static_cast<size_t>(k)] * s.shape_rmse[static_cast<size_t>(k)];
            ++n_anim;
        }
        ++n_cases;
    }
    std::printf("\nper-shape weight RMSE over %d layouts (animated: in how many of them the curves move it)\n", n_cases);
    std::printf("%-20s %8s %9s\n", "shape", "RMSE", "animated");
    for (int k = 0; k < kArkitShapeCount; ++k) {
        if (!rig.has(k)) {
            std::printf("%-20s %8s %9s\n", std::string(kArkitShapeNames[static_cast<size_t>(k)]).c_str(), "-", "(no shape)");
            continue;
        }
        std::printf("%-20s %8.4f %9d\n", std::string(kArkitShapeNames[static_cast<size_t>(k)]).c_str(),
                    std::sqrt(se[static_cast<size_t>(k)] / n_cases), animated_in[static_cast<size_t>(k)]);
    }
    std::printf("overall RMSE, all %d rig shapes: %.4f; animated shapes: %.4f\n", rig.shape_count(),
                std::sqrt(se_all / (n_cases * rig.shape_count())), std::sqrt(se_anim / std::max(1.0, n_anim)));
    std::printf("solve per frame: %.1f us with the %d supported shapes, %.1f us with all %d rig shapes\n",
                cost / n_cases, active, cost_all / n_cases, active_all);
    fs::remove_all(dir);
    return gate && !pass ? 1 : 0;
}
