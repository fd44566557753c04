#pragma once
// Scoring the solver on a SolveCase (tests/solve/solve_take.h): the take bound to the ICT
// neutral (through the binding the truth gives, or by bind::bind_take as `mofrag bind` does),
// solved by live::solve_take (as `mofrag solve` does), and deformed by BIDs through
// the same binding (live::deform_take, as `mofrag deform --binding` does). Shared by
// test_solve_accuracy and bench_solve.
#include <array>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "bind/bind.h"
#include "bind/binding_file.h"
#include "live/offline.h"
#include "live/solve_sink.h"
#include "replay/obj.h"
#include "replay/pc2.h"
#include "replay/take_io.h"
#include "solve/rig.h"
#include "tests/solve/solve_take.h"

namespace mofrag::test {

struct CaseScore {
    std::array<double, kArkitShapeCount> shape_rmse{};  ///< per ARKit shape over the frames
    double rmse_all = 0;       ///< over every shape of the rig and every frame
    double rmse_animated = 0;  ///< over the shapes the case's curves move
    std::vector<int> animated; ///< those shapes
    double rig_mesh_mm = 0;    ///< re-posed rig vs the true mesh, face area, mean over frames and vertices
    double bids_mesh_mm = 0;   ///< BIDs through the same binding vs the true mesh (0 when not run)
    double head_ypr_mean_rad = 0, head_ypr_max_rad = 0;  ///< head angles vs the truth (relative to frame 0)
    double mean_solve_us = 0;  ///< the solver per frame
    int markers = 0, active = 0;
    double bind_s = 0, solve_s = 0, bids_s = 0;  ///< wall time of each step
};

inline double mean_face_error(const Eigen::MatrixX3d& a, const Eigen::MatrixX3d& b) {
    return (a.topRows(kIctFaceArea) - b.topRows(kIctFaceArea)).rowwise().norm().mean();
}

/// The binding the truth gives: each skin marker on its true vertex (the actor's neutral is the
/// mesh's, so no retargeting), the band at its true place, the take's frame 0 pose.
inline bind::Binding truth_binding(const SolveCase& c, const solve::Rig& rig) {
    bind::Binding b;
    b.mesh_units_mm = 10;
    b.up_axis = 'y';
    b.take = "case.c3d";
    b.neutral_frame = 0;
    const Eigen::Isometry3d to_mesh = c.pose[0].inverse();
    b.take_to_mesh.R = to_mesh.linear();
    b.take_to_mesh.t = to_mesh.translation();
    for (int i = 0; i < c.skin; ++i) {
        bind::BoundMarker m;
        m.name = c.take.layout[i].name;
        m.vertex = c.vertex[static_cast<size_t>(i)];
        m.head = m.surface = rig.neutral.V.row(m.vertex).transpose();
        b.markers.push_back(m);
    }
    for (size_t j = 0; j < c.band_mm.size(); ++j)
        b.jig.push_back({c.take.layout[c.skin + static_cast<int>(j)].name, c.band_mm[j]});
    return b;
}

/// Scores one case. real_bind: bind the take with bind::bind_take (as `mofrag bind` does, the
/// neutral frame given); else through truth_binding(). The loaded rig is handed to the solve.
inline CaseScore score_case(const std::filesystem::path& ict, const Mesh& neutral_cm,
                            const std::shared_ptr<const solve::Rig>& rig_ptr, const SolveCase& c,
                            const std::filesystem::path& dir, bool with_bids = true, bool real_bind = false) {
    const solve::Rig& rig = *rig_ptr;
    namespace fs = std::filesystem;
    using clk = std::chrono::steady_clock;
    auto secs = [](clk::time_point a) { return std::chrono::duration<double>(clk::now() - a).count(); };
    CaseScore sc;
    auto t0 = clk::now();
    bind::Binding binding;
    if (real_bind) {
        bind::BindOptions bo;
        bo.neutral_frame = 0;
        binding = bind::bind_take(neutral_cm, ict / "generic_neutral_mesh.obj", c.take, "case.c3d", bo).binding;
    } else {
        binding = truth_binding(c, rig);
    }
    sc.bind_s = secs(t0);
    binding.mesh = ict / "generic_neutral_mesh.obj";
    bind::write_binding(dir / "case.binding.json", binding);
    replay::write_take(dir / "case.c3d", c.take);

    t0 = clk::now();
    live::SolveJob job;
    job.take = dir / "case.c3d";
    job.binding = dir / "case.binding.json";
    job.rig = ict;
    job.loaded_rig = rig_ptr;
    job.out = dir / "case.weights.json";
    const live::SolveSummary sum = live::solve_take(job);
    sc.solve_s = secs(t0);
    sc.mean_solve_us = sum.mean_solve_us;
    sc.markers = sum.markers;
    sc.active = static_cast<int>(sum.active.size());

    const size_t F = c.truth.size();
    std::array<double, kArkitShapeCount> se{};
    std::array<bool, kArkitShapeCount> moves{};
    for (size_t k = 0; k < F; ++k)
        for (int s = 0; s < kArkitShapeCount; ++s) {
            const double e = sum.weights[k].shapes[static_cast<size_t>(s)] - c.truth[k][static_cast<size_t>(s)];
            se[static_cast<size_t>(s)] += e * e;
            moves[static_cast<size_t>(s)] = moves[static_cast<size_t>(s)] || c.truth[k][static_cast<size_t>(s)] != 0;
        }
    double all = 0, anim = 0;
    int n_all = 0;
    for (int s = 0; s < kArkitShapeCount; ++s) {
        sc.shape_rmse[static_cast<size_t>(s)] = std::sqrt(se[static_cast<size_t>(s)] / static_cast<double>(F));
        if (!rig.has(s)) continue;
        all += se[static_cast<size_t>(s)];
        ++n_all;
        if (moves[static_cast<size_t>(s)]) {
            anim += se[static_cast<size_t>(s)];
            sc.animated.push_back(s);
        }
    }
    sc.rmse_all = std::sqrt(all / static_cast<double>(F * static_cast<size_t>(n_all)));
    sc.rmse_animated = sc.animated.empty() ? 0 : std::sqrt(anim / static_cast<double>(F * sc.animated.size()));

    const Eigen::Matrix3d axes = solve::head_axes('y');
    for (size_t k = 0; k < F; ++k) {
        const solve::HeadMotion m = solve::head_motion(c.pose[0], c.pose[k], axes);
        const double e = (sum.weights[k].head_ypr_rad - m.ypr_rad).cwiseAbs().maxCoeff();
        sc.head_ypr_mean_rad += e / static_cast<double>(F);
        sc.head_ypr_max_rad = std::max(sc.head_ypr_max_rad, e);
        sc.rig_mesh_mm += mean_face_error(solve::posed_rig(rig, sum.weights[k].shapes), solve::posed_rig(rig, c.truth[k])) /
                          static_cast<double>(F);
    }
    if (with_bids) {
        t0 = clk::now();
        live::DeformJob dj;
        dj.binding = dir / "case.binding.json";
        dj.markers = dir / "case.c3d";
        dj.out = dir / "case.pc2";
        live::deform_take(dj);
        const std::vector<Eigen::MatrixX3d> bids = replay::read_pc2(dj.out);
        for (size_t k = 0; k < F; ++k)
            sc.bids_mesh_mm += mean_face_error(bids[k], solve::posed_rig(rig, c.truth[k])) / static_cast<double>(F);
        sc.bids_s = secs(t0);
    }
    return sc;
}

}  // namespace mofrag::test
