#pragma once
// How well label() finds phone boundaries, on speech whose phone timing is known:
//  - Festival's own speech, spoken slower or faster than the reference and padded with
//    silence, so the truth is Festival's phone end times for that recording;
//  - recordings of real speakers with published phone labels (tests/data/real_speech).
// Each true boundary is matched to the nearest phone boundary label() writes.
#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "align/label.h"

namespace mofrag::align {

/// Shares of boundaries within 20 and 40 ms, and the error's mean and median.
struct BoundaryScore {
    int boundaries = 0;
    double within_20ms = 0, within_40ms = 0;  ///< shares, [0, 1]
    double mean_error_ms = 0, median_error_ms = 0, p90_error_ms = 0;
};
/// Error (ms) of each true boundary (the end of every `truth` segment but the last, leaving
/// out boundaries between two silences) to the nearest boundary between `phones` (s).
std::vector<double> boundary_errors_ms(const std::vector<Segment>& truth, const std::vector<Segment>& phones);
/// Summary of boundary errors (ms).
BoundaryScore boundary_score(std::vector<double> errors_ms);

/// One recording of real speech with published phone labels.
struct RealRecording {
    std::string name;                ///< file stem
    std::filesystem::path wav;
    std::string text;                ///< the prompt it reads
    std::vector<Segment> reference;  ///< its published phone labels, s
};
/// Every NAME.wav of `dir` with NAME.txt (the prompt) and NAME.lab (phone labels, HTK or
/// Festival format), sorted by name. Throws IoError if `dir` cannot be listed, FormatError /
/// IoError for a missing or bad prompt or label file.
std::vector<RealRecording> real_recordings(const std::filesystem::path& dir);

/// label() on one real recording against its published labels.
struct RealSpeechResult {
    std::string name;
    double duration_s = 0;  ///< length of the recording, s
    double seconds = 0;     ///< wall time of label(), s
    BoundaryScore score;
    std::vector<double> errors_ms;  ///< per true boundary, ms
    bool flagged = false;
    std::string reason;
    nlohmann::json to_json() const;
};
/// Labels `r` with `options` and scores its boundaries.
RealSpeechResult evaluate_recording(const RealRecording& r, const LabelOptions& options = {});

struct AccuracyOptions {
    std::vector<std::string> sentences;         ///< prompts (≥ 2 when wrong_takes is on)
    std::string recording_voice = "kal_diphone";  ///< Festival voice that speaks the "recording"
    std::string reference_voice = "kal_diphone";  ///< LabelOptions::voice
    std::uint64_t seed = 1;
    double stretch_min = 0.85, stretch_max = 1.25;  ///< Duration_Stretch of the recording, uniform
    double silence_max_s = 0.6;                     ///< leading and trailing silence added, uniform in [0.1, max]
    double noise_dbfs = -60;                        ///< white noise added to the whole recording (RMS)
    bool wrong_takes = true;   ///< also label each recording with another sentence's text (must be flagged)
    LabelOptions label;        ///< how label() aligns (its voice is reference_voice)
    bool valid(std::string* why) const;
};

struct SentenceResult {
    std::string text;
    double stretch = 1, lead_s = 0, trail_s = 0;
    int boundaries = 0;             ///< true phone boundaries compared
    double max_error_ms = 0;
    double score = 0, worst_word_score = 0;
    double dtw_cost = 0;            ///< Alignment::dtw_cost of the correct take
    std::string aligner;            ///< Alignment::aligner of the correct take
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
    int length_mismatches = 0;                 ///< recordings whose phone count differs from the truth's (informative)
    std::vector<SentenceResult> sentences;
    double seconds = 0;                        ///< wall time of the whole run
    nlohmann::json to_json() const;
};

/// Speaks each sentence with the recording voice (random stretch and silences from the seed),
/// labels it with its own text and (wrong_takes) with another sentence's, and matches every
/// true phone end (all but the last phone's) to the nearest boundary label() writes. progress(done, total) after each sentence.
AccuracyReport evaluate_accuracy(const AccuracyOptions& options,
                                 const std::function<void(int, int)>& progress = {});

}  // namespace mofrag::align
