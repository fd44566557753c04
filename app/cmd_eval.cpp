// mofrag eval synth: leave-one-sentence-out evaluation of synthesis against ground truth.
#include <cstdio>
#include <iostream>

#include "app/commands.h"
#include "core/error.h"
#include "core/progress.h"
#include "synth/evaluate.h"

namespace mofrag::app {

namespace fs = std::filesystem;

synth::UnitDatabase corpus_database_from_folder(const fs::path& dir, const std::string& source,
                                                std::vector<Eigen::MatrixXd>* truth_out);  // cmd_corpus.cpp

namespace {

struct EvalArgs {
    std::string corpus, holdout = "all", source = "auto", blend = "cosine";
    bool json = false, strict = false;
};

void print_row(const char* name, const synth::MethodScore& s) {
    std::printf("  %-10s %10.3f %11.3f %9.3f %8.3f   %s\n", name, s.lve_rms_mm, s.lve_mean_mm, s.rmse_mm, s.dtw_mm,
                s.join_jump ? std::to_string(*s.join_jump).c_str() : "-");
}

int run_eval(const EvalArgs& a) {
    std::vector<Eigen::MatrixXd> truth;
    const auto db = corpus_database_from_folder(a.corpus, a.source, &truth);
    synth::EvalOptions o;
    o.holdout = a.holdout;
    const auto blend = synth::blend_from_name(a.blend);
    if (!blend) throw UsageError("--blend must be linear, smoothstep, cosine or exponential");
    o.synth.blend = *blend;
    // A held-out sentence often holds the corpus's only take of some diphone: bridge those
    // with single-phone units joined at the phone boundary instead of skipping the take.
    o.synth.selection.missing = a.strict ? synth::MissingDiphone::Error : synth::MissingDiphone::PhoneFallback;
    Progress bar("leave-one-out", a.holdout == "all" ? db.take_count() : 1);
    const auto r = synth::evaluate_synthesis(db, truth, o, &bar);
    bar.finish();
    if (a.json) {
        std::cout << synth::eval_report_json(r) << '\n';
    } else {
        std::printf("leave-one-sentence-out over %d held-out takes (%zu skipped)\n", r.holdouts, r.skipped.size());
        std::printf("  %-10s %10s %11s %9s %8s   %s\n", "method", "LVE rms mm", "LVE mean mm", "RMSE mm", "DTW mm",
                    "join jump");
        print_row("greedy", r.greedy);
        print_row("viterbi", r.viterbi);
        print_row("viseme", r.viseme);
        print_row("dominance", r.dominance);
    }
    for (const auto& s : r.skipped) std::fprintf(stderr, "mofrag: warning: skipped %s\n", s.c_str());
    return 0;
}

}  // namespace

void add_eval_command(CLI::App& app, Run& run) {
    auto* sub = app.add_subcommand("eval", "Evaluation harnesses (eval synth)");
    sub->require_subcommand(1);
    auto a = std::make_shared<EvalArgs>();
    auto* s = sub->add_subcommand(
        "synth",
        "Leave-one-sentence-out resynthesis: each held-out take (and every take of the same sentence) is left out, "
        "its sentence is synthesised from the rest with its own phone timing and compared with truth/NAME.c3d "
        "(else the cleaned take). Methods: greedy, viterbi, and the baselines viseme (per-phone keyframes, linear) "
        "and dominance (Cohen-Massaro). Metrics: LVE (per-frame max lip-marker error; RMS and mean, mm), mean "
        "marker RMSE (mm), DTW-aligned error (mm), join_jump (largest velocity change within each join's "
        "cross-fade over the corpus's 95th-percentile frame-to-frame velocity change; null for baselines)");
    s->add_option("--corpus", a->corpus, "corpus folder")->required();
    s->add_option("--holdout", a->holdout, "all, or one take name");
    s->add_option("--source", a->source, "motion to synthesise from: auto, truth, clean, raw (as corpus build)");
    s->add_option("--blend", a->blend, "join cross-fade: linear, smoothstep, cosine, exponential");
    s->add_flag("--strict", a->strict,
                "skip held-out takes that need a diphone no other take has (default: bridge it with "
                "single-phone units joined at the phone boundary)");
    s->add_flag("--json", a->json,
                "print {\"holdouts\": N, \"methods\": {\"greedy\": M, \"viterbi\": M, \"viseme\": M, \"dominance\": M}}, "
                "M = {\"lve_rms_mm\", \"lve_mean_mm\", \"rmse_mm\", \"dtw_mm\", \"join_jump\"}");
    s->callback([&run, a] { run = [a]() -> int { return run_eval(*a); }; });
}

}  // namespace mofrag::app
