#include <cstdio>
#include <iostream>
#include <memory>

#include <nlohmann/json.hpp>

#include "align/label.h"
#include "app/commands.h"
#include "core/error.h"
#include "replay/json_file.h"
#include "replay/wav.h"

namespace mofrag::app {

namespace {

struct LabelArgs {
    std::string wav;
    std::string text;
    std::string out;
    std::vector<std::string> lexicons;
    bool json = false;
    bool strict = false;
    std::string aligner = "hmm";
    align::LabelOptions options;
};

int run_label(const LabelArgs& a) {
    align::LabelOptions options = a.options;
    const auto aligner = align::aligner_from_name(a.aligner);
    if (!aligner) throw UsageError("--aligner must be hmm or synth, got \"" + a.aligner + "\"");
    options.aligner = *aligner;
    for (const auto& f : a.lexicons)
        for (const auto& [word, phones] : align::read_lexicon(f)) options.lexicon[word] = phones;
    std::string why;
    if (!options.valid(&why)) throw UsageError(why);
    if (a.text.find_first_not_of(" \t\r\n") == std::string::npos) throw UsageError("--text is empty: give the prompt the take reads");
    const Audio audio = replay::read_wav(a.wav);
    const align::Alignment al = align::label(audio, a.text, options);
    align::LabelFiles files = align::label_files(a.out.empty() ? a.wav : a.out);
    if (!a.out.empty() && std::filesystem::path(a.out).extension() == ".TextGrid")
        files.textgrid = a.out;
    align::write_label(files, al);
    if (a.json) {
        nlohmann::json j = align::label_json(al);
        j["wav"] = replay::json_path(a.wav);
        j["textgrid"] = al.phones.empty() ? nlohmann::json(nullptr) : nlohmann::json(replay::json_path(files.textgrid));
        j["label_json"] = replay::json_path(files.json);
        std::cout << j.dump(2) << '\n';
    } else {
        std::printf("%s: %zu words, %zu phones, score %.2f (worst word \"%s\" %.2f), speech coverage %.0f%%\n",
                    a.wav.c_str(), al.words.size(), al.phones.size(), al.score, al.worst_word.c_str(),
                    al.worst_word_score, 100 * al.speech_coverage);
        for (const auto& w : al.warnings) std::printf("warning: %s\n", w.c_str());
        if (al.flagged) std::printf("FLAGGED: %s\n", al.reason.c_str());
        if (!al.phones.empty()) std::printf("wrote %s\n", files.textgrid.c_str());
        std::printf("wrote %s\n", files.json.c_str());
    }
    // Scripts stop on a take that does not match its prompt; the labels are written first.
    if (a.strict && al.flagged) throw Error(a.wav + ": flagged (--strict): " + al.reason);
    return 0;
}

}  // namespace

void add_label_command(CLI::App& app, Run& run) {
    auto args = std::make_shared<LabelArgs>();
    auto* sub = app.add_subcommand("label", "Phone and word labels (TextGrid) for a recording of a known prompt");
    sub->add_option("wav", args->wav, "the recording (WAV, or any file libsndfile reads)")->required();
    sub->add_option("--text", args->text, "the prompt the recording reads")->required();
    sub->add_option("--out", args->out, "NAME.TextGrid to write (default: beside the WAV); NAME.label.json goes beside it");
    sub->add_option("--voice", args->options.voice, "Festival voice of the reference rendering (kal_diphone, cmu_us_slt_arctic_hts)");
    sub->add_option("--lexicon", args->lexicons, "file of `word PHONES` lines for words no dictionary holds (repeatable)");
    sub->add_option("--aligner", args->aligner,
                    "hmm: PocketSphinx's acoustic model forced onto the prompt's phones (default); "
                    "synth: Festival's rendering time-warped onto the recording");
    sub->add_flag("--strict", args->strict, "exit 1 when the take is flagged (labels are still written)");
    sub->add_flag("--json", args->json, "print the labels and scores as one JSON object");
    sub->callback([&run, args] { run = [args]() -> int { return run_label(*args); }; });
}

}  // namespace mofrag::app
