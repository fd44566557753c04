#include <cstdio>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>

#include "app/commands.h"
#include "core/error.h"
#include "core/progress.h"
#include "live/solve_sink.h"

namespace mofrag::app {

namespace {

struct SolveArgs {
    std::string take, binding, rig, out;
    solve::SolverOptions options;
    bool json = false;
};

int run_solve(const SolveArgs& a) {
    live::SolveJob job;
    job.take = a.take;
    job.binding = a.binding;
    job.rig = a.rig;
    job.out = a.out;
    job.options = a.options;
    std::unique_ptr<Progress> bar;
    job.progress = [&](std::int64_t done, std::int64_t total) {
        if (!bar) bar = std::make_unique<Progress>("solving", total);
        bar->update(done);
        if (done == total) bar->finish();
    };
    const live::SolveSummary s = live::solve_take(job);
    if (a.json) {
        nlohmann::json j = {{"take", a.take},
                            {"binding", a.binding},
                            {"rig", a.rig},
                            {"out", a.out},
                            {"frames", s.frames},
                            {"invalid_frames", s.invalid_frames},
                            {"rate_hz", s.rate_hz},
                            {"markers", s.markers},
                            {"rig_shapes", s.rig_shapes},
                            {"active_shapes", s.active},
                            {"ignored_files", s.ignored},
                            {"rest_frame", s.rest_frame},
                            {"mean_solve_us", s.mean_solve_us},
                            {"max_solve_us", s.max_solve_us}};
        std::cout << j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace) << '\n';
        return 0;
    }
    std::printf("%s -> %s: %lld frames at %g Hz, %d markers, %zu of the rig's %d shapes active; mean solve %.1f us "
                "(max %.1f us)\n",
                a.take.c_str(), a.out.c_str(), static_cast<long long>(s.frames), s.rate_hz, s.markers, s.active.size(),
                s.rig_shapes, s.mean_solve_us, s.max_solve_us);
    if (s.invalid_frames > 0)
        std::printf("%lld frames had no head pose or too few markers (previous weights kept)\n",
                    static_cast<long long>(s.invalid_frames));
    return 0;
}

}  // namespace

void add_solve_command(CLI::App& app, Run& run) {
    auto* sub = app.add_subcommand("solve", "Solve a take's markers to ARKit blendshape weights and head pose for a rig");
    auto a = std::make_shared<SolveArgs>();
    sub->add_option("take", a->take, "TAKE.c3d (or .trc), capture space")->required();
    sub->add_option("--binding", a->binding, "BINDING.json from `mofrag bind` onto the rig's neutral mesh")->required();
    sub->add_option("--rig", a->rig, "rig folder: a neutral OBJ and one OBJ per ARKit-named shape")->required();
    sub->add_option("--out", a->out, "W.csv (Live Link Face CSV) or W.json (names, rate, weights and head pose)")
        ->required();
    sub->add_option("--temporal", a->options.temporal_mm2, "pull towards the previous frame's weights, mm² (default 2)");
    sub->add_option("--symmetry", a->options.symmetry_mm2, "pull Left/Right pairs together, mm² (default 0.5)");
    sub->add_option("--opposition", a->options.opposition_mm2, "cost of opposite shapes together, mm² (default 2)");
    sub->add_flag("--json", a->json, "print the summary as JSON");
    sub->callback([&run, a] { run = [a]() -> int { return run_solve(*a); }; });
}

}  // namespace mofrag::app
