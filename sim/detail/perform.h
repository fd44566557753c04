#pragma once
// Helpers of perform_sentence shared with tests (not a stable API).
#include <string>
#include <vector>

#include "core/take.h"

namespace mofrag::sim {

/// Festival's words relabelled with the written words when they spell them (Festival says
/// "a.m." as the words "a" "m": they become one word "am" spanning both); `spoken` unchanged
/// if they do not line up.
std::vector<WordSegment> merge_words(const std::vector<WordSegment>& spoken, const std::vector<std::string>& written);

/// The text handed to Festival for a sentence: grammar sentences through spoken_text(),
/// anything else unchanged.
std::string festival_text(const std::string& sentence);

}  // namespace mofrag::sim
