#pragma once
// The built-in actor's general sentence set: English beyond the time-domain grammar.
#include <string>
#include <vector>

namespace mofrag::sim {

/// The 720 IEEE "Harvard" sentences (1969), phonetically balanced, in their published order
/// (72 lists of 10): lower case, words separated by single spaces, punctuation left out.
const std::vector<std::string>& harvard_sentences();

}  // namespace mofrag::sim
