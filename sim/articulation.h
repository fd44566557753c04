#pragma once
#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "core/take.h"

namespace mofrag::sim {

/// The ARKit channels the articulation model drives, in column order of its output:
/// jawOpen, mouthClose, mouthFunnel, mouthPucker, mouthSmile_L, mouthSmile_R,
/// mouthStretch_L, mouthStretch_R, mouthRollLower, mouthRollUpper, mouthShrugLower,
/// mouthShrugUpper, mouthPress_L, mouthPress_R, mouthLowerDown_L, mouthLowerDown_R,
/// mouthUpperUp_L, mouthUpperUp_R, browInnerUp, cheekPuff.
const std::vector<std::string>& articulation_channels();

/// Articulator groups: channels of one group share a dominance (they move together).
enum class Articulator { Jaw, Seal, Round, Spread, Tuck, Brow };

/// What one phone asks of the face. Targets are ARKit weights in [0, 1] for the symmetric
/// channel (e.g. "mouthSmile" drives mouthSmile_L and mouthSmile_R). `seal` (0..1) is lip
/// closure; the model turns it into mouthClose = seal · jawOpen (ARKit's convention that
/// mouthClose ≤ jawOpen keeps the lips together while the jaw is open).
struct PhoneTarget {
    std::string phone;  ///< radio (ARPAbet-like) name, e.g. "uw"; mrpa names map onto these
    double jaw = 0, seal = 0, funnel = 0, pucker = 0, smile = 0, stretch = 0;
    double roll_lower = 0, roll_upper = 0, shrug_lower = 0, upper_up = 0, lower_down = 0,
           press = 0, puff = 0;
    /// Dominance (0..1) per articulator group, in Articulator order: how strongly the phone
    /// holds that articulator against its neighbours (Cohen–Massaro coarticulation).
    double dominance[6] = {0.3, 0.3, 0.3, 0.3, 0.3, 0.1};
    /// Extra look-ahead of the Round group, s: rounding spreads this far back across the
    /// preceding consonants (anticipatory rounding).
    double round_anticipation_s = 0;
};

/// The documented phone table (radio phone set of kal_diphone: aa ae ah ao aw ax axr ay b
/// ch d dh dx eh el em en er ey f g hh hv ih iy jh k l m n nx ng ow oy p r s sh t th uh uw
/// v w y z zh pau h# brth):
///   p b m em        bilabial closure: seal 1, jaw nearly shut, lips pressed (p b), high dominance
///   f v             lower-lip tuck under the upper teeth: mouthRollLower, mouthUpperUp
///   uw uh w ow oy   rounding / protrusion: mouthPucker, mouthFunnel, long anticipation
///   r er axr        light rounding
///   sh zh ch jh     protruded funnel, teeth close
///   s z             jaw shut, lips spread slightly
///   iy ih ey y      spreading: mouthSmile, mouthStretch, small jaw
///   aa ae ah ao aw ay eh  open vowels: jawOpen 0.35–0.6, mouthLowerDown
///   t d n l dx nx th dh k g ng hh  tongue / throat: lips free (low lip dominance)
///   pau h# brth     rest: lips together, jaw nearly closed, low dominance
std::vector<PhoneTarget> phone_table();

/// Target for a phone name: radio names directly; ARPAbet upper case with stress digits
/// ("UW1"), and mrpa names ("uu", "@", "ii", "oo", "ou", "#", …) through a fixed map.
/// Returns std::nullopt for an unknown phone.
std::optional<PhoneTarget> phone_target(const std::string& phone);

/// Per-take speaking style, drawn from a seed: so that two takes of a sentence differ.
struct ActorStyle {
    double duration_stretch = 1.0;  ///< Festival Duration_Stretch (> 1 slower), ~0.88–1.15
    double strength = 1.0;          ///< scales every target, ~0.85–1.15
    double jaw_gain = 1.0;          ///< extra jaw scale, ~0.85–1.15
    double round_gain = 1.0;        ///< extra rounding scale
    double asymmetry = 0.0;         ///< left − right gain difference, ~±0.1
    double dynamics_scale = 1.0;    ///< scales articulator time constants, ~0.85–1.2
    double timing_jitter_s = 0.008; ///< s.d. of per-phone timing offsets
    double brow_raise = 0.0;        ///< browInnerUp on the emphasised word, 0..0.35
    std::uint64_t seed = 0;         ///< seed of every other random choice of the take
};

/// A seeded style (deterministic for a seed).
ActorStyle sample_style(std::uint64_t seed);

/// Options of the articulation model.
struct ArticulationOptions {
    double jaw_time_constant_s = 0.060;  ///< second-order (critically damped) time constant
    double lip_time_constant_s = 0.045;  ///< for Round, Spread, Tuck; Seal uses 0.65 × this
    double brow_time_constant_s = 0.120;
    double lead_s = -1;  ///< motion leads the phone timing by this much; < 0 = the filters' own lag
    bool valid(std::string* why) const;
};

/// ARKit weights over time for a phone sequence: #frames × articulation_channels().size(),
/// frame f at time f / rate_hz, s from the first phone's start. Targets blended by dominance,
/// passed through second-order articulator dynamics, scaled by the style. `words` (optional)
/// gives the emphasised word for the brow raise. Throws mofrag::Error for an unknown phone.
Eigen::MatrixXd articulate(const std::vector<PhoneSegment>& phones,
                           const std::vector<WordSegment>& words, double rate_hz,
                           std::int64_t frame_count, const ActorStyle& style,
                           const ArticulationOptions& options = {});

}  // namespace mofrag::sim
