#pragma once
#include <string>
#include <string_view>
#include <vector>

#include "core/take.h"

namespace mofrag::synth {

/// Canonical form of a phone label: lower case, ARPAbet stress digits removed, and every
/// silence spelling ("", "sil", "sp", "sil", "h#", "#", "<sil>") mapped to "pau".
std::string normalise_phone(std::string_view label);

/// True for the silence phone "pau" (after normalise_phone).
bool is_silence(std::string_view phone);

/// True for a vowel or syllabic consonant of the radio / ARPAbet set (a syllable nucleus).
bool is_syllable_nucleus(std::string_view phone);

/// Visual class of a phone (bilabial, labiodental, rounded, …) used for context similarity;
/// phones of one class look alike on the lips. Unknown phones get their own class (-1).
int viseme_class(std::string_view phone);

/// Phones of a take made contiguous: labels normalised, zero-length phones dropped, gaps
/// between phones (and before the first / after the last, up to `duration_s` when > 0)
/// filled with "pau", and neighbouring "pau" merged. Times in seconds, as given.
std::vector<PhoneSegment> tile_phones(const std::vector<PhoneSegment>& phones, double duration_s);

}  // namespace mofrag::synth
