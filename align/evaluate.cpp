#include "align/evaluate.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <random>

#include <fstream>

#include "core/error.h"
#include "replay/htk_lab.h"
#include "replay/wav.h"
#include "tts/festival.h"

namespace mofrag::align {

namespace {
bool silence(const std::string& label) {
    return label == "pau" || label == "sil" || label == "h#" || label == "sp" || label == "brth" || label == "breath" ||
           label == "SIL" || label.empty();
}
}  // namespace

std::vector<double> boundary_errors_ms(const std::vector<Segment>& truth, const std::vector<Segment>& phones) {
    std::vector<double> ours;
    for (size_t i = 0; i + 1 < phones.size(); ++i) ours.push_back(phones[i].end_s);
    std::sort(ours.begin(), ours.end());
    std::vector<double> errors;
    for (size_t i = 0; i + 1 < truth.size(); ++i) {
        if (silence(truth[i].label) && silence(truth[i + 1].label)) continue;
        const double t = truth[i].end_s;
        double best = 1e9;
        auto it = std::lower_bound(ours.begin(), ours.end(), t);
        if (it != ours.end()) best = std::min(best, *it - t);
        if (it != ours.begin()) best = std::min(best, t - *std::prev(it));
        errors.push_back(best * 1000);
    }
    return errors;
}

BoundaryScore boundary_score(std::vector<double> errors) {
    BoundaryScore s;
    s.boundaries = static_cast<int>(errors.size());
    if (errors.empty()) return s;
    std::sort(errors.begin(), errors.end());
    const auto share = [&](double ms) {
        return static_cast<double>(std::upper_bound(errors.begin(), errors.end(), ms) - errors.begin()) /
               static_cast<double>(errors.size());
    };
    s.within_20ms = share(20);
    s.within_40ms = share(40);
    s.median_error_ms = errors[errors.size() / 2];
    s.p90_error_ms = errors[std::min(errors.size() - 1, errors.size() * 9 / 10)];
    double sum = 0;
    for (double e : errors) sum += e;
    s.mean_error_ms = sum / static_cast<double>(errors.size());
    return s;
}

std::vector<RealRecording> real_recordings(const std::filesystem::path& dir) {
    std::error_code ec;
    std::vector<RealRecording> out;
    for (std::filesystem::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
        const auto& p = it->path();
        if (p.extension() != ".wav") continue;
        RealRecording r;
        r.name = p.stem().string();
        r.wav = p;
        auto txt = p;
        txt.replace_extension(".txt");
        std::ifstream in(txt);
        if (!in) throw IoError(txt, "cannot open the prompt of " + p.filename().string());
        std::getline(in, r.text);
        if (r.text.find_first_not_of(" \t\r") == std::string::npos) throw FormatError(txt, "the prompt is empty");
        auto lab = p;
        lab.replace_extension(".lab");
        r.reference = replay::read_lab(lab);
        out.push_back(std::move(r));
    }
    if (ec) throw IoError(dir, "cannot list the folder: " + ec.message());
    std::sort(out.begin(), out.end(), [](const RealRecording& a, const RealRecording& b) { return a.name < b.name; });
    return out;
}

RealSpeechResult evaluate_recording(const RealRecording& r, const LabelOptions& options) {
    RealSpeechResult out;
    out.name = r.name;
    const Audio audio = replay::read_wav(r.wav);
    out.duration_s = audio.duration_s();
    const auto t0 = std::chrono::steady_clock::now();
    const Alignment a = label(audio, r.text, options);
    out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    out.flagged = a.flagged;
    out.reason = a.reason;
    out.errors_ms = boundary_errors_ms(r.reference, a.phones);
    out.score = boundary_score(out.errors_ms);
    return out;
}

nlohmann::json RealSpeechResult::to_json() const {
    return {{"name", name},
            {"duration_s", duration_s},
            {"seconds", seconds},
            {"boundaries", score.boundaries},
            {"within_20ms", score.within_20ms},
            {"within_40ms", score.within_40ms},
            {"mean_error_ms", score.mean_error_ms},
            {"median_error_ms", score.median_error_ms},
            {"p90_error_ms", score.p90_error_ms},
            {"flagged", flagged},
            {"reason", reason}};
}

bool AccuracyOptions::valid(std::string* why) const {
    if (sentences.empty() || (wrong_takes && sentences.size() < 2)) {
        if (why) *why = wrong_takes ? "the accuracy run needs at least 2 sentences" : "the accuracy run needs sentences";
        return false;
    }
    if (!(stretch_min > 0.2 && stretch_max <= 5 && stretch_min <= stretch_max)) {
        if (why) *why = "stretch range must lie in (0.2, 5]";
        return false;
    }
    if (!(silence_max_s >= 0.1 && silence_max_s <= 10)) {
        if (why) *why = "silence_max_s must be in [0.1, 10]";
        return false;
    }
    return true;
}

AccuracyReport evaluate_accuracy(const AccuracyOptions& options, const std::function<void(int, int)>& progress) {
    std::string why;
    if (!options.valid(&why)) throw UsageError(why);
    const auto t0 = std::chrono::steady_clock::now();
    AccuracyReport report;
    report.options = options;
    std::mt19937_64 rng(options.seed);
    std::uniform_real_distribution<double> stretch(options.stretch_min, options.stretch_max);
    std::uniform_real_distribution<double> silence(0.1, options.silence_max_s);
    std::normal_distribution<float> noise(0.f, static_cast<float>(std::pow(10.0, options.noise_dbfs / 20)));
    std::vector<double> errors;
    LabelOptions lo = options.label;
    lo.voice = options.reference_voice;
    const int n = static_cast<int>(options.sentences.size());
    for (int k = 0; k < n; ++k) {
        SentenceResult r;
        r.text = options.sentences[static_cast<size_t>(k)];
        r.stretch = stretch(rng);
        r.lead_s = silence(rng);
        r.trail_s = silence(rng);
        tts::SpeakOptions so;
        so.voice = options.recording_voice;
        so.duration_stretch = r.stretch;
        const tts::Utterance spoken = tts::speak(r.text, so);
        Audio rec = spoken.audio;
        const auto lead = static_cast<size_t>(std::lround(r.lead_s * rec.sample_rate));
        const auto trail = static_cast<size_t>(std::lround(r.trail_s * rec.sample_rate));
        r.lead_s = static_cast<double>(lead) / rec.sample_rate;
        rec.samples.insert(rec.samples.begin(), lead, 0.f);
        rec.samples.insert(rec.samples.end(), trail, 0.f);
        for (float& s : rec.samples) s += noise(rng);

        const Alignment a = label(rec, r.text, lo);
        r.score = a.score;
        r.worst_word_score = a.worst_word_score;
        r.dtw_cost = a.dtw_cost;
        r.aligner = a.aligner;
        r.flagged = a.flagged;
        r.reason = a.reason;
        ++report.correct_takes;
        if (a.flagged) ++report.false_flags;
        if (a.phones.size() != spoken.phones.size()) ++report.length_mismatches;
        std::vector<Segment> truth = spoken.phones;
        for (auto& p : truth) p.start_s += r.lead_s, p.end_s += r.lead_s;
        for (double e : boundary_errors_ms(truth, a.phones)) {
            errors.push_back(e);
            r.max_error_ms = std::max(r.max_error_ms, e);
            ++r.boundaries;
        }
        if (options.wrong_takes) {
            std::uniform_int_distribution<int> other(0, n - 2);
            int j = other(rng);
            if (j >= k) ++j;
            r.wrong_text = options.sentences[static_cast<size_t>(j)];
            const Alignment w = label(rec, r.wrong_text, lo);
            r.wrong_flagged = w.flagged;
            r.wrong_score = w.score;
            r.wrong_worst_word_score = w.worst_word_score;
            ++report.wrong_takes;
            if (w.flagged) ++report.wrong_flagged;
        }
        report.sentences.push_back(r);
        if (progress) progress(k + 1, n);
    }
    const BoundaryScore score = boundary_score(errors);
    report.boundaries = score.boundaries;
    report.within_20ms = score.within_20ms;
    report.within_40ms = score.within_40ms;
    report.median_error_ms = score.median_error_ms;
    report.p90_error_ms = score.p90_error_ms;
    report.mean_error_ms = score.mean_error_ms;
    report.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return report;
}

nlohmann::json AccuracyReport::to_json() const {
    nlohmann::json per = nlohmann::json::array();
    for (const auto& s : sentences)
        per.push_back({{"text", s.text}, {"stretch", s.stretch}, {"lead_s", s.lead_s}, {"trail_s", s.trail_s},
                       {"boundaries", s.boundaries}, {"max_error_ms", s.max_error_ms}, {"score", s.score},
                       {"worst_word_score", s.worst_word_score}, {"dtw_cost", s.dtw_cost}, {"aligner", s.aligner},
                       {"flagged", s.flagged}, {"reason", s.reason}, {"wrong_text", s.wrong_text},
                       {"wrong_flagged", s.wrong_flagged}, {"wrong_score", s.wrong_score},
                       {"wrong_worst_word_score", s.wrong_worst_word_score}});
    return {{"recording_voice", options.recording_voice},
            {"aligner", aligner_name(options.label.aligner)},
            {"reference_voice", options.reference_voice},
            {"seed", options.seed},
            {"sentences", static_cast<int>(sentences.size())},
            {"boundaries", boundaries},
            {"within_20ms", within_20ms},
            {"within_40ms", within_40ms},
            {"median_error_ms", median_error_ms},
            {"p90_error_ms", p90_error_ms},
            {"mean_error_ms", mean_error_ms},
            {"correct_takes", correct_takes},
            {"false_flags", false_flags},
            {"false_flag_rate", correct_takes ? static_cast<double>(false_flags) / correct_takes : 0.0},
            {"wrong_takes", wrong_takes},
            {"wrong_flagged", wrong_flagged},
            {"wrong_flag_rate", wrong_takes ? static_cast<double>(wrong_flagged) / wrong_takes : 0.0},
            {"length_mismatches", length_mismatches},
            {"seconds", seconds},
            {"per_sentence", per}};
}

}  // namespace mofrag::align
