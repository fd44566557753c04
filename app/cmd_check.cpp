#include <unistd.h>

#include <cstdio>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>

#include "app/commands.h"
#include "check/check.h"
#include "core/error.h"
#include "live/tracks.h"
#include "viewer/video.h"

namespace mofrag::app {

namespace {

struct CheckArgs {
    std::string suite, speed = "max", junit, json, render_failures, keep;
    int jobs = 1;
    bool update = false;
    // check init
    std::string init_dir, init_out, rig, mesh, layout, binding;
};

// A failing case's face beside its golden, each its own point cache on the neutral mesh.
std::string render_failure(const check::FailureVideo& v) {
    live::PointCacheTrack out(v.output_pc2, v.mesh_obj, v.rate_hz);
    live::PointCacheTrack golden(v.golden_pc2, v.mesh_obj, v.rate_hz);
    viewer::VideoJob job;
    job.main = &out;
    job.side = &golden;
    job.out = v.video;
    job.fps = 30;
    const viewer::VideoSummary s = viewer::render_video(job);
    return s.out.string() + " (left: output, right: golden; " + std::to_string(s.frames) + " frames)";
}

void write_file(const std::string& path, const std::string& text) {
    std::ofstream f(path);
    f << text;
    if (!f) throw IoError(path, "cannot write");
}

int run_check(const CheckArgs& a) {
    if (a.suite.empty()) throw UsageError("check: give a SUITE file (or `check init DIR --out SUITE`)");
    check::CheckOptions o;
    const auto speed = check::speed_from_name(a.speed);
    if (!speed) throw UsageError("--speed must be max or realtime, got '" + a.speed + "'");
    o.speed = *speed;
    o.jobs = a.jobs;
    o.update = a.update;
    if (!a.keep.empty()) o.keep = a.keep;
    if (!a.render_failures.empty()) {
        o.render_failures = a.render_failures;
        o.render = render_failure;
    }
    std::string why;
    if (!o.valid(&why)) throw UsageError(why);
    const check::Suite suite = check::read_suite(a.suite);
    const bool tty = ::isatty(STDERR_FILENO) != 0;
    auto progress = [tty](const check::CaseResult& r, int done, int total) {
        if (r.verdict == "running") {
            if (tty) std::fprintf(stderr, "\r\033[K[%d/%d] running %s", done, total, r.name.c_str());
            return;
        }
        std::fprintf(stderr, "%s[%d/%d] %s %s (%.1f s)\n", tty ? "\r\033[K" : "", done, total, r.name.c_str(),
                     r.verdict.c_str(), r.seconds);
    };
    const check::SuiteReport rep = check::run_suite(suite, o, progress);
    std::cout << check::table(rep);
    if (!a.junit.empty()) write_file(a.junit, check::junit_xml(rep));
    if (!a.json.empty()) write_file(a.json, check::to_json(rep).dump(2) + "\n");
    return rep.ok() ? 0 : 1;
}

int run_init(const CheckArgs& a) {
    std::optional<nlohmann::json> face;
    if (!a.binding.empty() && (!a.mesh.empty() || !a.layout.empty() || !a.rig.empty()))
        throw UsageError("--binding is the whole face: no --rig, --mesh or --layout with it");
    if (!a.binding.empty()) {
        face = nlohmann::json{{"binding", std::filesystem::absolute(a.binding).string()}};
    } else if (!a.mesh.empty()) {
        if (a.layout.empty()) throw UsageError("--mesh needs --layout");
        face = nlohmann::json{{"mesh", std::filesystem::absolute(a.mesh).string()},
                              {"layout", std::filesystem::absolute(a.layout).string()}};
    } else if (!a.rig.empty()) {
        face = nlohmann::json{{"rig", a.rig == "procedural" || a.rig == "none"
                                          ? a.rig
                                          : std::filesystem::absolute(a.rig).string()}};
    }
    const nlohmann::json s = check::init_suite(a.init_dir, a.init_out, face);
    std::printf("mofrag check init: %s: %zu cases; record the goldens with: mofrag check %s --update\n",
                a.init_out.c_str(), s["cases"].size(), a.init_out.c_str());
    return 0;
}

}  // namespace

void add_check_command(CLI::App& app, Run& run) {
    auto a = std::make_shared<CheckArgs>();
    auto* sub = app.add_subcommand("check", "Replay a suite of sessions through the live path and compare with goldens");
    sub->add_option("suite", a->suite, "suite JSON file");
    sub->add_option("--speed", a->speed, "max (unpaced) or realtime")->capture_default_str();
    sub->add_option("-j,--jobs", a->jobs, "cases run at once")->capture_default_str();
    sub->add_option("--junit", a->junit, "write JUnit XML here");
    sub->add_option("--json", a->json, "write the verdicts as JSON here");
    sub->add_option("--render-failures", a->render_failures, "folder for videos of failing faces beside their goldens");
    sub->add_flag("--update", a->update, "(re)write the goldens from this run");
    sub->add_option("--keep", a->keep, "keep every case's outputs in this folder (default: failing cases only, in SUITE_STEM.out/)");
    auto* init = sub->add_subcommand("init", "Write a suite with one case per take / session log in a folder");
    init->add_option("dir", a->init_dir, "folder of .c3d / .trc / .mfl files")->required();
    init->add_option("--out", a->init_out, "suite file to write")->required();
    init->add_option("--rig", a->rig, "face of every case: procedural, a rig folder or none");
    init->add_option("--mesh", a->mesh, "face of every case: an OBJ (with --layout)");
    init->add_option("--layout", a->layout, "layout JSON binding markers to --mesh");
    init->add_option("--binding", a->binding, "face of every case: BINDING.json from `mofrag bind`");
    init->callback([a, &run] { run = [a] { return run_init(*a); }; });
    sub->callback([a, sub, init, &run] {
        if (init->parsed()) return;
        (void)sub;
        run = [a] { return run_check(*a); };
    });
}

}  // namespace mofrag::app
