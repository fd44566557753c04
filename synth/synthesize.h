#pragma once
#include <optional>
#include <string>
#include <vector>

#include "core/take.h"
#include "synth/blend.h"
#include "synth/rbf.h"
#include "synth/select.h"
#include "synth/unit_database.h"
#include "tts/festival.h"

namespace mofrag::synth {

/// Options of synthesize().
struct SynthOptions {
    double rate_hz = 0;                  ///< output frame rate, Hz; 0 = the corpus's rate
    SelectMethod select = SelectMethod::Greedy;
    SelectionOptions selection;          ///< costs, overlap fraction, missing-diphone policy
    BlendKind blend = BlendKind::Cosine; ///< cross-fade g(u) at the joins
    double blend_decay = 5.0;            ///< λ of BlendKind::Exponential
    int context_frames = 6;              ///< source frames kept beyond each fragment's ends
    RbfOptions rbf;                      ///< resampling
    /// Output length in frames; 0 = round(duration × rate) with duration the audio's
    /// (or the last phone's end when there is no audio).
    int frame_count = 0;
    bool valid(std::string* why) const;
};

/// Where one unit of a synthesised utterance came from.
struct UnitUse {
    std::string take;                 ///< source take name
    int take_index = 0;               ///< index in the unit database
    int source_first_phone = 0;       ///< first phone within the source take
    int target_first_phone = 0;       ///< first target phone it covers
    std::vector<std::string> phones;  ///< the phones it covers (source = target labels)
    std::string kind;                 ///< "sentence", "words", "syllables", "diphone", "phone" or "phones"
    double source_start_s = 0, source_end_s = 0;  ///< source span used between its joins, s
    double target_start_s = 0, target_end_s = 0;  ///< where that span lands in the output, s
    double target_cost = 0, join_cost = 0;
};

/// A synthesised utterance.
struct SynthResult {
    /// Markers (database layout, mm, head space) at the output rate, with the target's phones
    /// and words and the utterance audio (when given). frames[n] is at n / rate s.
    Take take;
    std::vector<UnitUse> units;
    std::vector<double> join_times_s;   ///< centre of each join (between units k and k+1), s
    std::vector<double> join_widths_s;  ///< width of each cross-fade, s
    /// Units the corpus lacked and what stood in (SelectionOptions::missing = PhoneFallback).
    std::vector<StandIn> stand_ins;
};

/// Animates `target` (phones with times, words, audio; phones are normalised and tiled
/// first) from fragments of `db`: select, time-warp each fragment so its phone boundaries
/// land on the target's, RBF-resample to the output grid, cross-fade at the joins. Throws
/// UsageError for invalid options, mofrag::Error when the corpus cannot cover the target
/// (see select_units: by default missing units have stand-ins, listed in the result).
SynthResult synthesize(const UnitDatabase& db, const tts::Utterance& target, const SynthOptions& options);

}  // namespace mofrag::synth
