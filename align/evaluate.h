#pragma once
// How well label() finds phone boundaries, on speech whose phone timing is known: Festival's
// own speech, spoken slower or faster than the reference and padded with silence, so the
// truth is Festival's phone end times for that recording.
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "align/label.h"

namespace mofrag::align {

struct AccuracyOptions {
    std::vector<std::string> sentences;         ///< prompts (≥ 2 when wrong_takes is on)
    std::string recording_voice = "kal_diphone";  ///< Festival voice that speaks the "recording"
    std::string reference_voice = "kal_diphone";  ///< LabelOptions::voice
    std::uint64_t seed = 1;
    double stretch_min = 0.85, stretch_max = 1.25;  ///< Duration_Stretch of the recording, uniform
    double silence_max_s = 0.6;                     ///< leading and trailing silence added, uniform in [0.1, max]
    double noise_dbfs = -60;                        ///< white noise added to the whole recording (RMS)
    bool wrong_takes = true;   ///< also label each recording with another sentence's text (must be flagged)
    bool valid(std::string* why) const;
};

struct SentenceResult {
    std::string text;
    double stretch = 1, lead_s = 0, trail_s = 0;
    int boundaries = 0;             ///< phone boundaries compared (0: the phone sequences differ in length)
    double max_error_ms = 0;
    double score = 0, worst_word_score = 0;
    bool flagged = false;           ///< the correct take was flagged (a false flag)
    std::string reason;
    std::string wrong_text;         ///< the prompt the wrong take was labelled with
    bool wrong_flagged = false;
    double wrong_score = 0, wrong_worst_word_score = 0;
};

struct AccuracyReport {
    AccuracyOptions options;
    int boundaries = 0;
    double within_20ms = 0, within_40ms = 0;   ///< shares of boundaries, [0, 1]
    double median_error_ms = 0, p90_error_ms = 0, mean_error_ms = 0;
    int correct_takes = 0, false_flags = 0;
    int wrong_takes = 0, wrong_flagged = 0;
    int length_mismatches = 0;                 ///< recordings whose phone count differs from the reference's
    std::vector<SentenceResult> sentences;
    double seconds = 0;                        ///< wall time of the whole run
    nlohmann::json to_json() const;
};

/// Speaks each sentence with the recording voice (random stretch and silences from the seed),
/// labels it with its own text and (wrong_takes) with another sentence's, and compares every
/// phone end (all but the last phone's) with the truth. progress(done, total) after each sentence.
AccuracyReport evaluate_accuracy(const AccuracyOptions& options,
                                 const std::function<void(int, int)>& progress = {});

}  // namespace mofrag::align
