#pragma once
#include <set>
#include <string>
#include <vector>

#include "core/progress.h"
#include "synth/unit_database.h"

namespace mofrag::synth {

/// The units a corpus (or a sentence) has, as `corpus suggest` counts them:
/// - diphones: adjacent phone pairs "a-b" of the phones as the database tiles them
///   (normalised, repeated pauses merged, so "pau-pau" never occurs), pauses included;
/// - words: the word labels, lower case;
/// - syllable contexts: each syllable nucleus (vowel or syllabic consonant) with the phones
///   either side, "l-v+r" ("pau" at a sentence end).
struct UnitSets {
    std::set<std::string> diphones, words, contexts;
};

/// The units of every take of `db`.
UnitSets corpus_units(const UnitDatabase& db);
/// The units of one sentence: phones (any labels; normalised here) and words.
UnitSets sentence_units(const std::vector<std::string>& phones, const std::vector<std::string>& words);

/// How much of some running text a corpus's diphones cover, counted per occurrence (token)
/// and per distinct diphone (type), as text_coverage() measures it.
struct TextCoverage {
    int sentences = 0;
    int diphone_tokens = 0, covered_tokens = 0;  ///< every adjacent phone pair of the text
    int diphone_types = 0, covered_types = 0;    ///< distinct pairs
    /// Diphones of the text the corpus lacks, most frequent first (ties by name), with counts.
    std::vector<std::pair<std::string, int>> missing;
    double token_share() const { return diphone_tokens ? static_cast<double>(covered_tokens) / diphone_tokens : 1.0; }
    double type_share() const { return diphone_types ? static_cast<double>(covered_types) / diphone_types : 1.0; }
};

/// A candidate prompt with Festival's phones and words for it.
struct PromptCandidate {
    std::string text;                 ///< as given (the prompt the actor reads)
    std::vector<std::string> phones;  ///< Festival's phones, "pau" at both ends
    std::vector<std::string> words;   ///< Festival's words
};

/// The sentences of running text: paragraphs (separated by blank lines) joined into one line
/// each, then cut after '.', '!', '?', ';' or ':' (with any closing quote or bracket); runs of
/// white space become one space; pieces with no letter are left out.
std::vector<std::string> running_text_sentences(const std::vector<std::string>& lines);

/// The share of the diphones of `text` (Festival's phones of each of its sentences, tiled as
/// the database tiles them) that `corpus` has.
TextCoverage text_coverage(const UnitSets& corpus, const std::vector<PromptCandidate>& text);

/// Festival's phones and words (tts::speak without audio) for each text; `spoken[i]`, when
/// given (same length), is what Festival reads for texts[i] (e.g. "a.m." for "am"). `where`
/// names the texts in errors ("FILE: line"); the text's 1-based number and the text follow it. Throws
/// mofrag::Error naming the sentence when Festival cannot speak it or finds no phone in it.
std::vector<PromptCandidate> prompt_candidates(const std::vector<std::string>& texts,
                                               const std::vector<std::string>& spoken, const std::string& where,
                                               Progress* progress = nullptr);

/// One chosen prompt and what it adds.
struct SuggestedPrompt {
    int candidate = 0;  ///< index into the candidates
    std::string text;
    std::vector<std::string> new_diphones, new_words, new_contexts;  ///< sorted
    int diphones_after = 0, words_after = 0, contexts_after = 0;     ///< covered counts after it
};

/// What suggest_prompts() chose.
struct SuggestReport {
    int candidates = 0;
    int diphones_before = 0, words_before = 0, contexts_before = 0;  ///< the corpus's own
    int diphones_after = 0, words_after = 0, contexts_after = 0;     ///< with every pick
    /// Diphones in the corpus or in some candidate (the most any choice can reach).
    int diphones_reachable = 0;
    std::vector<std::string> missing_after;  ///< candidate diphones still uncovered, sorted
    std::vector<SuggestedPrompt> picks;
};

/// Greedy choice of up to `count` candidates (count ≤ 0: until nothing more is gained): each
/// step takes the candidate adding the most diphones the corpus and the earlier picks lack,
/// ties broken by new words, then by new syllable contexts, then by candidate order; its units
/// then count as covered. Stops early when no candidate adds any unit. Candidates repeating
/// an earlier pick's text are never picked twice.
SuggestReport suggest_prompts(const UnitDatabase& db, const std::vector<PromptCandidate>& candidates, int count);

}  // namespace mofrag::synth
