#pragma once
#include <cstdint>
#include <set>
#include <string>
#include <vector>

namespace mofrag::sim {

/// The report's time-domain grammar:
///   the time is now {exactly | just after | a little after | almost}
///   [{five past | ten past | quarter past | twenty past | twenty five past | half past |
///     twenty five to | twenty to | quarter to | ten to | five to}] {one … twelve}
///   {in the morning | in the afternoon | am | pm}
/// Sentences are lower case, words separated by single spaces ("twenty five", "am", "pm").
/// 4 × 12 × 12 × 4 = 2304 sentences.
std::vector<std::string> grammar_sentences();

/// Every word that occurs in the grammar (sorted, unique).
std::set<std::string> grammar_words();

/// `count` distinct grammar sentences chosen with `seed` so that together they contain every
/// grammar word (needs count ≥ the size of a cover, about 12). Same seed → same list.
/// Throws mofrag::UsageError if count is 0, above 2304, or too small to cover every word.
std::vector<std::string> choose_sentences(int count, std::uint64_t seed);

/// The text handed to Festival for a grammar sentence: "am" / "pm" are written "a.m." /
/// "p.m." so they are spoken as letters; every other word is unchanged.
std::string spoken_text(const std::string& sentence);

/// Words of a sentence split on spaces.
std::vector<std::string> sentence_words(const std::string& sentence);

/// A file-system-friendly take name for sentence number `index` (0-based): "take_001".
std::string take_name(int index);

}  // namespace mofrag::sim
