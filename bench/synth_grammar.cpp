// Harness: synthesise every sentence of the time grammar that is not in a corpus.
// Usage: bench_synth_grammar CORPUS_DIR [--limit N] [--fallback] [--viterbi]. Prints one JSON object:
// {"sentences", "in_corpus", "synthesised", "failed", "failures": [first 20 "sentence: why"],
//  "mean_ms_excluding_festival", "max_ms_excluding_festival", "units_mean"}.
#include <chrono>
#include <cstdlib>
#include <iostream>
#include <nlohmann/json.hpp>
#include <set>

#include "sim/grammar.h"
#include "synth/corpus_io.h"
#include "synth/synthesize.h"
#include "tts/festival.h"

using namespace mofrag;

int main(int argc, char** argv) {
    if (argc < 2) {
        std::cerr << "usage: bench_synth_grammar CORPUS_DIR [--limit N]\n";
        return 2;
    }
    size_t limit = 1u << 30;
    synth::SynthOptions opt;
    for (int i = 2; i < argc; ++i) {
        const std::string a = argv[i];
        if (a == "--limit" && i + 1 < argc) limit = static_cast<size_t>(std::atoi(argv[++i]));
        else if (a == "--fallback") opt.selection.missing = synth::MissingDiphone::PhoneFallback;
        else if (a == "--viterbi") opt.select = synth::SelectMethod::Viterbi;
    }
    const auto db = synth::UnitDatabase::load(synth::database_path(argv[1]));
    std::set<std::string> in_corpus;
    for (const auto& t : db.takes()) in_corpus.insert(t.text);
    int total = 0, skipped = 0, ok = 0, failed = 0;
    double sum_ms = 0, max_ms = 0, units = 0;
    nlohmann::json failures = nlohmann::json::array();
    tts::SpeakOptions so;
    so.audio = false;
    for (const auto& s : sim::grammar_sentences()) {
        if (static_cast<size_t>(total) >= limit) break;
        ++total;
        // Corpus take texts are their word tiers: the written words for the built-in corpus
        // ("am"), Festival's spoken words ("a m") for others; either counts.
        const auto u = tts::speak(sim::spoken_text(s), so);
        std::string words;
        for (const auto& w : u.words) words += (words.empty() ? "" : " ") + w.label;
        if (in_corpus.count(s) || in_corpus.count(words)) {
            ++skipped;
            continue;
        }
        try {
            const auto t0 = std::chrono::steady_clock::now();
            const auto r = synth::synthesize(db, u, opt);
            const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
            sum_ms += ms;
            max_ms = std::max(max_ms, ms);
            units += static_cast<double>(r.units.size());
            ++ok;
        } catch (const std::exception& e) {
            ++failed;
            if (failures.size() < 20) failures.push_back(s + ": " + e.what());
        }
    }
    nlohmann::json j{{"sentences", total}, {"in_corpus", skipped}, {"synthesised", ok}, {"failed", failed},
                     {"failures", failures}, {"mean_ms_excluding_festival", ok ? sum_ms / ok : 0.0},
                     {"max_ms_excluding_festival", max_ms}, {"units_mean", ok ? units / ok : 0.0}};
    std::cout << j.dump() << '\n';
    return failed == 0 ? 0 : 1;
}
