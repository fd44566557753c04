#pragma once
// Realism of lip motion against a real speaker: lip aperture (upper- to lower-lip midline
// distance) of two recordings of the same sentence, their timelines mapped onto each other
// word by word, compared by Pearson correlation.
#include <Eigen/Core>
#include <optional>
#include <string>
#include <vector>

#include "core/take.h"

namespace mofrag::synth {

/// A lip-aperture curve: the distance between two markers at each frame where both are seen.
struct ApertureCurve {
    std::vector<double> time_s;    ///< seconds from the take's first frame, increasing
    std::vector<double> value_mm;  ///< same length, mm
    int frames_unseen = 0;         ///< frames left out: a lip marker occluded there
};

/// Aperture of `take` between markers `upper` and `lower` (frames where either is occluded
/// are left out). Throws Error naming the take's markers if either name is not in the take,
/// or if fewer than two frames see both.
ApertureCurve lip_aperture(const Take& take, const std::string& upper, const std::string& lower);

/// The first (upper, lower) pair of `candidates` whose two markers are both in `take`'s
/// layout, or std::nullopt.
std::optional<std::pair<std::string, std::string>> lip_marker_pair(
    const Take& take, const std::vector<std::pair<std::string, std::string>>& candidates);

/// Options of realism().
struct RealismOptions {
    double rate_hz = 100;        ///< resampling rate on the reference timeline, Hz
    double max_lag_s = 0.15;     ///< the best-lag search covers ±this, s (0: no search)
    bool valid(std::string* why) const;
};

/// Result of comparing a take's aperture with a reference's.
struct RealismScore {
    double r = 0;                     ///< Pearson r of the two apertures over the matched words
    double best_lag_s = 0;            ///< shift of the take (s, + = take later) with the largest r
    double r_best_lag = 0;            ///< r at that shift
    int samples = 0;                  ///< resampled points r is computed over
    int words_matched = 0;            ///< words of the reference matched in the take
    int words_reference = 0, words_take = 0;
    int frames_unseen_reference = 0, frames_unseen_take = 0;  ///< frames left out of each curve
    double span_reference_s = 0, span_take_s = 0;  ///< first matched word start to last end, s
    /// Aperture statistics over the compared span, mm: mean, s.d., min, max.
    double reference_mean_mm = 0, reference_sd_mm = 0, reference_min_mm = 0, reference_max_mm = 0;
    double take_mean_mm = 0, take_sd_mm = 0, take_min_mm = 0, take_max_mm = 0;
};

/// Lower-case word with everything but letters, digits and apostrophes removed
/// ("DON'T," → "don't"); the form words are matched in.
std::string normalised_word(const std::string& word);

/// Compares `take` with `reference`: their words (labels compared as normalised_word()) are
/// matched as the longest common subsequence; each matched word's start and end map the
/// reference timeline onto the take's, piecewise linearly (knots that would not increase on
/// both timelines are dropped); the reference span from the first matched word's start to
/// the last one's end is resampled at rate_hz, each aperture interpolated linearly at its own
/// time, and r is the Pearson correlation of the two (so offset and scale of either aperture,
/// e.g. sensor placement, do not count). The lag search shifts the take's times by up to
/// ±max_lag_s in steps of 1 / rate_hz. Throws Error if fewer than two words match, if the
/// span holds fewer than 3 samples, or if either aperture is constant over it.
RealismScore realism(const ApertureCurve& reference, const std::vector<WordSegment>& reference_words,
                     const ApertureCurve& take, const std::vector<WordSegment>& take_words,
                     const RealismOptions& options = {});

/// The score as a one-line JSON object (the fields of RealismScore by their names).
std::string realism_json(const RealismScore& score);

}  // namespace mofrag::synth
