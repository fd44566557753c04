#pragma once
#include <string>
#include <string_view>
#include <vector>

#include "core/take.h"
#include "synth/unit_database.h"

namespace mofrag::synth {

/// How units are chosen for a target phone sequence.
enum class SelectMethod {
    Greedy,   ///< FIND-UNIT / APPEND-UNIT: longest fragment first, ties by target cost
    Viterbi,  ///< lowest total target + join cost over all candidate fragments
};
std::string_view select_name(SelectMethod m);
std::optional<SelectMethod> select_from_name(std::string_view name);

/// What to do when the corpus lacks a unit the target needs: two neighbouring target phones
/// that never occur together (a diphone), or a phone that never occurs at all.
enum class MissingDiphone {
    Error,         ///< throw, naming the diphone or phone and the word it is in
    /// The best available unit stands in: at a missing diphone, single-phone units joined at
    /// the phone boundary; for a missing phone, the corpus phone of the same viseme class (lips
    /// alike) that occurs most, else one of the nearest class. Each stand-in is reported.
    PhoneFallback,
};

/// A unit the corpus lacked and what stood in for it.
struct StandIn {
    std::string kind;      ///< "diphone" or "phone"
    std::string missing;   ///< "ih-t" or "b"
    std::string used;      ///< "ih | t" (single phones joined at the boundary) or "p"
    std::string word;      ///< the word(s) it is in, "" when unknown
    int target_phone = 0;  ///< the target phone (the diphone's first)
    /// One line for a user: `no diphone 'ih-t' (in "it"): single-phone units joined there`.
    std::string message() const;
};

/// Weights and limits of unit selection (costs are dimensionless: durations as log ratios,
/// positions and velocities in units of the corpus's own RMS movement).
struct SelectionOptions {
    double duration_weight = 1.0;   ///< Σ |ln(source / target phone duration)|
    double context_weight = 0.5;    ///< mismatch of the phones either side of the fragment
    double join_position_weight = 1.0;  ///< position mismatch over the join overlap
    double join_velocity_weight = 0.5;  ///< velocity mismatch at the join
    double unit_weight = 0.2;       ///< cost per unit (Viterbi): favours fewer joins
    int max_candidates = 12;        ///< occurrences kept per (start, length) by target cost
    int max_scan = 400;             ///< occurrences scored per (start, length) at most
    double overlap_fraction = 0.5;  ///< join overlap as a fraction of the phone it lies in
    MissingDiphone missing = MissingDiphone::PhoneFallback;
    bool valid(std::string* why) const;
};

/// One selected fragment: target phones [target_first, target_first + length) are taken
/// from phones [source.first_phone, …) of take source.take.
struct UnitChoice {
    Occurrence source;
    int target_first = 0;
    int length = 0;
    double target_cost = 0;
    double join_cost = 0;  ///< cost of the join with the previous unit (0 for the first)
};

/// Phone ids of target phones in `db` (-1 for a phone the corpus lacks).
std::vector<std::int32_t> target_ids(const UnitDatabase& db, const std::vector<PhoneSegment>& phones);

/// Chooses units covering the target phones (normalised, contiguous, s). Consecutive units
/// share one phone (they join in its middle, diphone style) unless a PhoneFallback join puts
/// them side by side. `words` only improves messages. With MissingDiphone::Error, throws
/// mofrag::Error naming the missing phone or diphone (and its word) when the corpus cannot
/// cover the target; with PhoneFallback, the stand-ins used go to `stand_ins` (when given),
/// and it throws only when no phone of the corpus can stand in for a missing one.
std::vector<UnitChoice> select_units(const UnitDatabase& db, const std::vector<PhoneSegment>& phones,
                                     const std::vector<WordSegment>& words, SelectMethod method,
                                     const SelectionOptions& options, std::vector<StandIn>* stand_ins = nullptr);

/// Target cost of using occurrence `o` for target phones [first, first + length).
double target_cost(const UnitDatabase& db, const std::vector<PhoneSegment>& phones,
                   const std::vector<std::int32_t>& ids, Occurrence o, int first, int length,
                   const SelectionOptions& options);

}  // namespace mofrag::synth
