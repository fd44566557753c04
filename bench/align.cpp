// Alignment accuracy of align::label; prints one JSON object.
//   bench_align [--sentences N] [--seed S] [--voice V] [--reference-voice V] [--no-wrong]
//               [--aligner hmm|synth] [--shifts 1-4] [--refine-ms R] [--frame-rate 100|200]
//               [--real DIR]...
// Without --real: Festival speech with known timing and wrong-sentence takes. Sentences: the
// first N of sim::choose_sentences(N, seed) (the time grammar), spoken as sim::spoken_text says.
// With --real DIR (repeatable): every recording of real speech in DIR (NAME.wav, NAME.txt,
// NAME.lab; e.g. tests/data/real_speech) against its published phone labels, per recording
// and pooled, with label()'s wall time per second of audio.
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
    std::vector<std::string> real_dirs;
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
        else if (a == "--aligner") {
            const auto al = align::aligner_from_name(next());
            if (!al) {
                std::fprintf(stderr, "bench_align: --aligner is hmm or synth\n");
                return 2;
            }
            o.label.aligner = *al;
        } else if (a == "--refine-ms") o.label.refine_radius_s = std::stod(next()) / 1000;
        else if (a == "--frame-rate") o.label.hmm_frame_rate = std::stoi(next());
        else if (a == "--shifts") o.label.hmm_shifts = std::stoi(next());
        else if (a == "--real") real_dirs.push_back(next());
        else {
            std::fprintf(stderr, "bench_align: unknown option %s\n", a.c_str());
            return 2;
        }
    }
    if (!reference_given) o.reference_voice = o.recording_voice;
    o.seed = seed;
    try {
        if (!real_dirs.empty()) {
            align::LabelOptions lo = o.label;
            lo.voice = o.reference_voice;
            nlohmann::json per = nlohmann::json::array();
            std::vector<double> all;
            double audio_s = 0, seconds = 0;
            // Loading Festival's voice and PocketSphinx's model (a few seconds, once per
            // process) is left out of the timing: one untimed labelling first.
            for (const auto& dir : real_dirs)
                if (const auto rs = align::real_recordings(dir); !rs.empty()) {
                    align::evaluate_recording(rs.front(), lo);
                    break;
                }
            for (const auto& dir : real_dirs)
                for (const auto& r : align::real_recordings(dir)) {
                    const auto res = align::evaluate_recording(r, lo);
                    all.insert(all.end(), res.errors_ms.begin(), res.errors_ms.end());
                    audio_s += res.duration_s;
                    seconds += res.seconds;
                    per.push_back(res.to_json());
                    std::fprintf(stderr, "%s\n", r.name.c_str());
                }
            const auto pooled = align::boundary_score(all);
            nlohmann::json out = {{"aligner", align::aligner_name(lo.aligner)},
                                  {"refine_ms", lo.refine_radius_s * 1000},
                                  {"frame_rate", lo.hmm_frame_rate},
                                  {"shifts", lo.hmm_shifts},
                                  {"boundaries", pooled.boundaries},
                                  {"within_20ms", pooled.within_20ms},
                                  {"within_40ms", pooled.within_40ms},
                                  {"mean_error_ms", pooled.mean_error_ms},
                                  {"median_error_ms", pooled.median_error_ms},
                                  {"audio_s", audio_s},
                                  {"seconds", seconds},
                                  {"seconds_per_audio_second", audio_s > 0 ? seconds / audio_s : 0.0},
                                  {"recordings", per}};
            std::cout << out.dump(2) << '\n';
            return 0;
        }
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
