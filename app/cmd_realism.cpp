// mofrag realism: lip aperture of a take against a real speaker's recording of the same
// sentence (e.g. electromagnetic articulography converted by scripts/ema_convert).
#include <cstdio>
#include <iostream>

#include "app/commands.h"
#include "core/error.h"
#include "replay/take_io.h"
#include "replay/textgrid.h"
#include "synth/realism.h"

namespace mofrag::app {

namespace {

struct RealismArgs {
    std::string reference, reference_words, reference_markers;
    std::string take, take_words, take_markers;
    synth::RealismOptions options;
    bool json = false;
};

std::pair<std::string, std::string> marker_pair(const std::string& spec) {
    const auto comma = spec.find(',');
    if (comma == std::string::npos || comma == 0 || comma + 1 == spec.size() || spec.find(',', comma + 1) != std::string::npos)
        throw UsageError("markers must be UPPER,LOWER (two names), not '" + spec + "'");
    return {spec.substr(0, comma), spec.substr(comma + 1)};
}

/// The take with its words: from `words_path` when given, else the TextGrid beside it.
Take take_with_words(const std::string& path, const std::string& words_path) {
    Take t = replay::read_take(path);
    if (!words_path.empty()) {
        const auto grid = replay::read_textgrid(words_path);
        const replay::TextGridTier* tier = grid.tier("words");
        if (!tier) tier = grid.tier("word");
        if (!tier) throw FormatError(words_path, "no \"words\" tier");
        t.words = replay::labelled_segments(*tier);
    }
    if (t.words.empty())
        throw FormatError(path, "no word labels (a \"words\" tier in the TextGrid beside it, or pass its words file)");
    return t;
}

synth::ApertureCurve aperture(const Take& t, const std::string& path, const std::string& spec) {
    // The built-in actor's (and the corpus layout's) upper- and lower-lip midline markers,
    // then the usual names of EMA lip sensors.
    const std::vector<std::pair<std::string, std::string>> defaults{{"UL1", "LL1"}, {"UL", "LL"}};
    std::optional<std::pair<std::string, std::string>> pair;
    if (!spec.empty())
        pair = marker_pair(spec);
    else
        pair = synth::lip_marker_pair(t, defaults);
    if (!pair) throw FormatError(path, "no lip midline markers (UL1/LL1 or UL/LL); name them with the markers option");
    try {
        return synth::lip_aperture(t, pair->first, pair->second);
    } catch (const FormatError&) {
        throw;
    } catch (const Error& e) {
        throw FormatError(path, e.what());
    }
}

int run_realism(const RealismArgs& a) {
    std::string why;
    if (!a.options.valid(&why)) throw UsageError(why);
    if (!a.reference_markers.empty()) marker_pair(a.reference_markers);
    if (!a.take_markers.empty()) marker_pair(a.take_markers);
    const Take ref = take_with_words(a.reference, a.reference_words);
    const Take take = take_with_words(a.take, a.take_words);
    const auto s = synth::realism(aperture(ref, a.reference, a.reference_markers), ref.words,
                                  aperture(take, a.take, a.take_markers), take.words, a.options);
    // What the score leaves out is said, never dropped silently.
    if (s.words_matched < s.words_reference || s.words_matched < s.words_take)
        std::fprintf(stderr, "mofrag: realism: %d of %d reference words matched in the take's %d; the rest are not compared\n",
                     s.words_matched, s.words_reference, s.words_take);
    if (s.frames_unseen_reference > 0 || s.frames_unseen_take > 0)
        std::fprintf(stderr, "mofrag: realism: frames without both lip markers left out: %d of the reference, %d of the take\n",
                     s.frames_unseen_reference, s.frames_unseen_take);
    if (a.json) {
        std::cout << synth::realism_json(s) << '\n';
    } else {
        std::printf("lip aperture r = %.3f over %d words (%d samples; best lag %+.0f ms: r = %.3f)\n", s.r,
                    s.words_matched, s.samples, 1000 * s.best_lag_s, s.r_best_lag);
        std::printf("  reference mean %.2f mm, s.d. %.2f, range %.2f..%.2f over %.3f s\n", s.reference_mean_mm,
                    s.reference_sd_mm, s.reference_min_mm, s.reference_max_mm, s.span_reference_s);
        std::printf("  take      mean %.2f mm, s.d. %.2f, range %.2f..%.2f over %.3f s\n", s.take_mean_mm,
                    s.take_sd_mm, s.take_min_mm, s.take_max_mm, s.span_take_s);
    }
    return 0;
}

}  // namespace

void add_realism_command(CLI::App& app, Run& run) {
    auto a = std::make_shared<RealismArgs>();
    auto* s = app.add_subcommand(
        "realism",
        "Lip aperture (upper- to lower-lip midline marker distance) of a take against a reference recording of the "
        "same sentence (a real speaker): both timelines mapped onto each other piecewise linearly at the matched "
        "words' boundaries, resampled, and compared by Pearson r (offset and scale of either aperture do not count)");
    s->add_option("--reference", a->reference, "reference take (.trc, .c3d), e.g. from scripts/ema_convert")->required();
    s->add_option("--reference-words", a->reference_words, "its TextGrid with a words tier (default: the one beside it)");
    s->add_option("--reference-markers", a->reference_markers, "UPPER,LOWER lip markers (default UL1,LL1 else UL,LL)");
    s->add_option("--take", a->take, "take to judge (.c3d, .trc): simulated, synthesised or captured")->required();
    s->add_option("--take-words", a->take_words, "its TextGrid with a words tier (default: the one beside it)");
    s->add_option("--take-markers", a->take_markers, "UPPER,LOWER lip markers (default UL1,LL1 else UL,LL)");
    s->add_option("--rate", a->options.rate_hz, "resampling rate on the reference timeline, Hz")->capture_default_str();
    s->add_option("--max-lag", a->options.max_lag_s, "best-lag search range, ± s")->capture_default_str();
    s->add_flag("--json", a->json,
                "print {\"r\", \"best_lag_s\", \"r_best_lag\", \"samples\", \"words_matched\", \"words_reference\", "
                "\"words_take\", \"span_reference_s\", \"span_take_s\", \"reference_mean_mm\", \"reference_sd_mm\", "
                "\"reference_min_mm\", \"reference_max_mm\", \"take_mean_mm\", \"take_sd_mm\", \"take_min_mm\", "
                "\"take_max_mm\"}");
    s->callback([&run, a] { run = [a]() -> int { return run_realism(*a); }; });
}

}  // namespace mofrag::app
