#pragma once
#include <cstdint>
#include <functional>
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

/// Diphones of a phone sequence as synthesis joins them: every adjacent pair "a-b" after
/// repeated silences ("pau pau") are merged; the pair "pau-pau" never occurs. Sorted, unique.
std::set<std::string> diphones_of(const std::vector<std::string>& phones);

/// Festival's phones (radio set of kal_diphone, "pau" at both ends, zero-length phones left
/// out, as tts::speak gives them) of every grammar sentence, spoken as spoken_text() says,
/// in grammar_sentences() order. Computed once per process on first use (all 2304 sentences
/// through Festival's front end, about 4 ms each: ~10 s); thread-safe. Throws mofrag::Error if
/// Festival cannot speak a sentence. `progress(done, 2304)` is called from the calling thread
/// while they are computed (on the first call only).
const std::vector<std::vector<std::string>>& grammar_phones(const std::function<void(int, int)>& progress = {});

/// Every diphone (diphones_of) of every grammar sentence, sorted.
std::set<std::string> grammar_diphones();

/// How many sentences choose_sentences(…, seed) needs: `words` to contain every grammar word,
/// `diphones` to contain every grammar word and every grammar diphone (the default corpus).
struct CoverSize {
    int words = 0;     ///< sentences until every word is in
    int diphones = 0;  ///< sentences until every word and every diphone is in
};
CoverSize cover_size(std::uint64_t seed);

/// `count` distinct grammar sentences chosen with `seed`: a greedy cover that first contains
/// every grammar word (sentences adding the most unseen words, ties by unseen diphones), then
/// every grammar diphone (sentences adding the most unseen diphones), then random others.
/// A count between the word cover and the diphone cover gives the first `count` sentences of
/// the cover. The list is shuffled with the seed, so any prefix is a varied sample. Same
/// seed → same list. Throws mofrag::UsageError if count is 0, above 2304, or too small to
/// cover every word; mofrag::Error if Festival cannot speak the grammar.
std::vector<std::string> choose_sentences(int count, std::uint64_t seed);

/// The text handed to Festival for a grammar sentence: "am" / "pm" are written "a.m." /
/// "p.m." so they are spoken as letters; every other word is unchanged.
std::string spoken_text(const std::string& sentence);

/// Words of a sentence split on spaces.
std::vector<std::string> sentence_words(const std::string& sentence);

/// A file-system-friendly take name for sentence number `index` (0-based): "take_001".
std::string take_name(int index);

}  // namespace mofrag::sim
