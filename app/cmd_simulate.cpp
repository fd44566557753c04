#include <iostream>
#include <nlohmann/json.hpp>

#include "app/commands.h"
#include "core/error.h"
#include "core/progress.h"
#include "sim/corpus.h"
#include "sim/general_set.h"

namespace mofrag::app {

namespace {

struct SimulateArgs {
    sim::CorpusOptions options;
    std::string layout, text;
    bool json = false;
    bool sentences_given = false;
};

int run_simulate(const SimulateArgs& a) {
    sim::CorpusOptions o = a.options;
    if (!a.layout.empty()) o.layout = a.layout;
    if (!a.text.empty()) o.text = a.text;
    if (o.set == "general" && !a.sentences_given) o.sentences = static_cast<int>(sim::harvard_sentences().size());
    std::string why;
    if (!o.valid(&why)) throw UsageError(why);
    std::unique_ptr<Progress> p;
    sim::CorpusSummary s = sim::write_corpus(o, [&](int done, int total) {
        if (!p) p = std::make_unique<Progress>("simulating", total);
        p->update(done);
    });
    if (p) p->finish();
    if (a.json) {
        nlohmann::json j = {{"out", s.out.string()},         {"rig", s.rig},
                            {"takes", s.takes},              {"frames", s.frames},
                            {"audio_s", s.seconds},          {"markers", s.markers},
                            {"seed", o.seed},                {"rate_hz", o.actor.rate_hz},
                            {"names", s.names},              {"unused_channels", s.unused_channels}};
        std::cout << j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace) << '\n';
    } else {
        std::cout << "wrote " << s.takes << " takes (" << s.frames << " frames, " << s.seconds << " s of speech, "
                  << s.markers << " markers) to " << s.out.string() << '\n';
        if (!s.unused_channels.empty()) {
            std::cout << "rig has no shape for:";
            for (const auto& c : s.unused_channels) std::cout << ' ' << c;
            std::cout << '\n';
        }
    }
    return 0;
}

}  // namespace

void add_simulate_command(CLI::App& app, Run& run) {
    auto args = std::make_shared<SimulateArgs>();
    auto* sub = app.add_subcommand("simulate", "Generate the built-in speaking actor's corpus (C3D, WAV, TextGrid, truth)");
    sub->add_option("--out", args->options.out, "Output folder")->required();
    auto* sentences = sub->add_option("--sentences", args->options.sentences,
                                      "Sentences to record: of the time grammar, chosen for coverage (every word, and every "
                                      "diphone from about 35 on); of the general set, the first N (default all 720)")
                          ->capture_default_str();
    sub->add_option("--set", args->options.set,
                    "Built-in sentences: time (the time-domain grammar) or general (the 720 IEEE Harvard sentences)")
        ->capture_default_str();
    sub->add_option("--seed", args->options.seed, "Seed of sentences, styles and capture errors")->capture_default_str();
    sub->add_option("--rig", args->options.rig, "'procedural' or a folder of ARKit-named OBJs")->capture_default_str();
    sub->add_option("--layout", args->layout, "Layout JSON binding markers to rig vertices");
    sub->add_option("--rate", args->options.actor.rate_hz, "Capture frame rate, Hz")->capture_default_str();
    sub->add_option("--text", args->text, "Prompts, one a line, instead of a built-in set");
    sub->add_option("--noise", args->options.actor.capture.noise_mm, "Marker noise s.d., mm")->capture_default_str();
    sub->add_option("--threads", args->options.threads, "Motion threads (0 = all cores)")->capture_default_str();
    sub->add_flag("--json", args->json, "Print the summary as JSON");
    sub->callback([&run, args, sentences] {
        args->sentences_given = sentences->count() > 0;
        run = [args] { return run_simulate(*args); };
    });
}

}  // namespace mofrag::app
