// Gap-fill evaluation on a real facial capture (protocol of Gløersen & Federolf 2016): hide
// random stretches of valid data (fixed seed; lengths 5, 10, 25, 50, 100 frames), fill them,
// report the mean Euclidean error (mm) by gap length for the DCT, PCA and automatic fills and
// for linear and cubic-Hermite interpolation baselines. Then the take is cleaned and
// stabilised and the head markers' residual reported. Prints one JSON object.
//
//   bench_gapfill_eval [FILE.c3d] [--trials N] [--seed S]
#include <chrono>
#include <cstdio>
#include <cstring>
#include <iostream>
#include <nlohmann/json.hpp>
#include <random>
#include <string>

#include "clean/clean.h"
#include "clean/gap_fill.h"
#include "clean/rigid_removal.h"
#include "replay/c3d.h"

using namespace mofrag;
using namespace mofrag::clean;

namespace {

bool ok(const Take& t, int f, int m) {
    return f >= 0 && f < t.frame_count() && t.frames[static_cast<size_t>(f)].valid(m) &&
           t.frames[static_cast<size_t>(f)].P.row(m).allFinite();
}
Eigen::RowVector3d at(const Take& t, int f, int m) { return t.frames[static_cast<size_t>(f)].P.row(m); }

Eigen::MatrixX3d linear_fill(const Take& t, const Gap& g) {
    const Eigen::RowVector3d a = at(t, g.start - 1, g.marker), b = at(t, g.start + g.length, g.marker);
    Eigen::MatrixX3d out(g.length, 3);
    for (int i = 0; i < g.length; ++i) {
        const double u = static_cast<double>(i + 1) / (g.length + 1);
        out.row(i) = (1 - u) * a + u * b;
    }
    return out;
}

// Cubic Hermite between the frames bounding the gap, tangents from second-order one-sided
// differences of the data outside the gap.
Eigen::MatrixX3d hermite_fill(const Take& t, const Gap& g) {
    const int m = g.marker, s = g.start, e = g.start + g.length;
    const Eigen::RowVector3d p0 = at(t, s - 1, m), p1 = at(t, e, m);
    const Eigen::RowVector3d m0 = 0.5 * (3 * at(t, s - 1, m) - 4 * at(t, s - 2, m) + at(t, s - 3, m));
    const Eigen::RowVector3d m1 = 0.5 * (-3 * at(t, e, m) + 4 * at(t, e + 1, m) - at(t, e + 2, m));
    const double h = g.length + 1;  // frames between p0 and p1
    Eigen::MatrixX3d out(g.length, 3);
    for (int i = 0; i < g.length; ++i) {
        const double u = static_cast<double>(i + 1) / h;
        const double h00 = 2 * u * u * u - 3 * u * u + 1, h10 = u * u * u - 2 * u * u + u;
        const double h01 = -2 * u * u * u + 3 * u * u, h11 = u * u * u - u * u;
        out.row(i) = h00 * p0 + h10 * h * m0 + h01 * p1 + h11 * h * m1;
    }
    return out;
}

double mean_error(const Eigen::MatrixX3d& est, const Take& t, const Gap& g) {
    double s = 0;
    for (int i = 0; i < g.length; ++i) s += (est.row(i) - at(t, g.start + i, g.marker)).norm();
    return s / g.length;
}

}  // namespace

int main(int argc, char** argv) {
    std::string path = std::string(MOFRAG_DEFAULT_SHARED_DATA) + "/c3d/sample_29__Facial-Sing.c3d";
    int trials = 100;
    unsigned seed = 20160101;
    for (int i = 1; i < argc; ++i) {
        if (!std::strcmp(argv[i], "--trials") && i + 1 < argc) trials = std::atoi(argv[++i]);
        else if (!std::strcmp(argv[i], "--seed") && i + 1 < argc) seed = static_cast<unsigned>(std::atol(argv[++i]));
        else path = argv[i];
    }
    if (const char* env = std::getenv("MOFRAG_SHARED_DATA"); env && argc == 1)
        path = std::string(env) + "/c3d/sample_29__Facial-Sing.c3d";
    Take take;
    try {
        replay::C3dReadOptions ro;
        ro.read_analog = false;
        ro.warn = [](const std::string&) {};
        take = replay::read_c3d(path, ro);
    } catch (const std::exception& e) {
        std::fprintf(stderr, "gapfill_eval: %s\n", e.what());
        return 1;
    }
    const int M = take.marker_count(), T = static_cast<int>(take.frame_count());
    const std::vector<int> jig = jig_rows_by_name(take.layout);
    std::vector<int> targets;
    for (int i = 0; i < M; ++i)
        if (take.layout[i].name.rfind("Unlabeled", 0) != 0) targets.push_back(i);

    // Real occlusion in the file.
    std::int64_t missing = 0;
    int real_gaps = 0;
    for (int m = 0; m < M; ++m) {
        for (const Gap& g : find_gaps(take, m)) {
            ++real_gaps;
            missing += g.length;
        }
    }

    GapFillOptions fo;
    fo.rigid_rows = jig;
    std::mt19937 rng(seed);
    nlohmann::json out;
    out["file"] = path;
    out["frames"] = T;
    out["markers"] = M;
    out["rate_hz"] = take.rate_hz;
    out["jig"] = nlohmann::json::array();
    for (int r : jig) out["jig"].push_back(take.layout[r].name);
    out["real_gaps"] = real_gaps;
    out["real_missing_samples"] = missing;
    out["seed"] = seed;
    out["trials_per_length"] = trials;
    out["target_markers"] = targets.size();
    nlohmann::json rows = nlohmann::json::array();
    bool beats = true;
    const auto t0 = std::chrono::steady_clock::now();
    for (int len : {5, 10, 25, 50, 100}) {
        double e[5] = {0, 0, 0, 0, 0};
        int n = 0, auto_pca = 0, attempts = 0;
        while (n < trials && attempts < trials * 1000) {
            ++attempts;
            const int m = targets[rng() % targets.size()];
            const int s = 3 + static_cast<int>(rng() % static_cast<unsigned>(std::max(1, T - len - 6)));
            bool clean = true;
            for (int f = s - 3; f < s + len + 3 && clean; ++f) clean = ok(take, f, m);
            if (!clean) continue;
            const Gap g{m, s, len};
            Take hidden = take;
            for (int f = s; f < s + len; ++f) hidden.frames[static_cast<size_t>(f)].state[static_cast<size_t>(m)] = SampleState::Occluded;
            GapFiller filler(hidden, fo);
            const auto d = filler.estimate(g, FillMethod::Dct);
            const auto p = filler.estimate(g, FillMethod::Pca);
            FillMethod chosen = FillMethod::None;
            const auto a = filler.estimate(g, FillMethod::Auto, &chosen);
            if (!d || !p || !a) continue;  // same gaps for every method
            e[0] += mean_error(*d, take, g);
            e[1] += mean_error(*p, take, g);
            e[2] += mean_error(*a, take, g);
            e[3] += mean_error(linear_fill(take, g), take, g);
            e[4] += mean_error(hermite_fill(take, g), take, g);
            auto_pca += chosen == FillMethod::Pca;
            ++n;
        }
        for (double& x : e) x /= std::max(1, n);
        const bool b = e[2] < e[3] && e[2] < e[4];
        beats = beats && b && n > 0;
        rows.push_back({{"length", len},
                        {"gaps", n},
                        {"dct_mm", e[0]},
                        {"pca_mm", e[1]},
                        {"auto_mm", e[2]},
                        {"linear_mm", e[3]},
                        {"hermite_mm", e[4]},
                        {"auto_chose_pca", n > 0 ? static_cast<double>(auto_pca) / n : 0.0},
                        {"auto_beats_baselines", b}});
        std::fprintf(stderr, "gap %3d: dct %.3f pca %.3f auto %.3f linear %.3f hermite %.3f (n=%d)\n", len, e[0], e[1],
                     e[2], e[3], e[4], n);
    }
    out["mean_error_by_length"] = rows;
    out["auto_beats_baselines_at_every_length"] = beats;
    out["fill_eval_seconds"] = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

    // Clean + stabilise the real take; residual of the head markers in head space.
    nlohmann::json st = nlohmann::json::object();
    for (const char* mode : {"none", "rts"}) {
        CleanOptions co;
        co.filter = *filter_mode_from_name(mode);
        co.stabilize = true;
        try {
            const CleanResult r = clean::clean(take, co);
            st[mode] = {{"head_markers_residual_rms_mm", r.report.head_residual_rms_mm},
                        {"rigid_fit_rms_mean_mm", r.report.stabilize.rms_mean_mm},
                        {"rigid_fit_rms_p95_mm", r.report.stabilize.rms_p95_mm},
                        {"jig_fit_rms_mean_mm", r.report.stabilize.jig_rms_mean_mm},
                        {"stable", r.report.stable},
                        {"frames_jig", r.report.stabilize.jig_frames},
                        {"frames_degraded", r.report.stabilize.degraded_frames},
                        {"frames_held", r.report.stabilize.held_frames},
                        {"outliers_rejected", r.report.rejected},
                        {"gaps_filled", r.report.gaps_filled},
                        {"gaps_found", r.report.gaps_found}};
        } catch (const std::exception& ex) {
            st[mode] = {{"error", ex.what()}};
        }
    }
    out["stabilized"] = st;
    std::cout << out.dump(2) << '\n';
    return 0;
}
