// Alignment accuracy of align::label on Festival speech with known phone timing, and how
// often wrong-sentence takes are flagged; prints one JSON object.
//   bench_align [--sentences N] [--seed S] [--voice V] [--reference-voice V] [--no-wrong]
// Sentences: the first N of sim::choose_sentences(N, seed) (the time grammar), spoken as
// sim::spoken_text says.
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <string>

#include "align/evaluate.h"
#include "sim/grammar.h"

int main(int argc, char** argv) {
    using namespace mofrag;
    int count = 40;
    std::uint64_t seed = 17;
    align::AccuracyOptions o;
    bool reference_given = false;
    for (int i = 1; i < argc; ++i) {
        const std::string a = argv[i];
        auto next = [&]() -> std::string {
            if (i + 1 >= argc) {
                std::fprintf(stderr, "bench_align: %s needs a value\n", a.c_str());
                std::exit(2);
            }
            return argv[++i];
        };
        if (a == "--sentences") count = std::stoi(next());
        else if (a == "--seed") seed = std::stoull(next());
        else if (a == "--voice") o.recording_voice = next();
        else if (a == "--reference-voice") o.reference_voice = next(), reference_given = true;
        else if (a == "--no-wrong") o.wrong_takes = false;
        else {
            std::fprintf(stderr, "bench_align: unknown option %s\n", a.c_str());
            return 2;
        }
    }
    if (!reference_given) o.reference_voice = o.recording_voice;
    o.seed = seed;
    try {
        // choose_sentences needs at least a word cover; take more and keep the first `count`.
        auto chosen = sim::choose_sentences(std::max(count, 40), seed);
        chosen.resize(static_cast<size_t>(count));
        for (const auto& s : chosen) o.sentences.push_back(sim::spoken_text(s));
        const auto report = align::evaluate_accuracy(o, [](int done, int total) {
            std::fprintf(stderr, "\r%d/%d", done, total);
        });
        std::fprintf(stderr, "\n");
        std::cout << report.to_json().dump(2) << '\n';
    } catch (const std::exception& e) {
        std::fprintf(stderr, "bench_align: %s\n", e.what());
        return 1;
    }
    return 0;
}
