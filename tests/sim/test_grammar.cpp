#include <gtest/gtest.h>

#include <set>

#include "core/error.h"
#include "sim/grammar.h"

using namespace mofrag;
using namespace mofrag::sim;

namespace {
// The grammar's vocabulary, written out from the report's grammar (not from the code).
const std::set<std::string> kVocabulary = {
    "the", "time", "is", "now", "exactly", "just", "after", "a", "little", "almost", "five", "past",
    "ten", "quarter", "twenty", "half", "to", "one", "two", "three", "four", "six", "seven", "eight",
    "nine", "eleven", "twelve", "in", "morning", "afternoon", "am", "pm"};
}  // namespace

TEST(Grammar, EnumeratesEveryCombinationOnce) {
    auto all = grammar_sentences();
    EXPECT_EQ(all.size(), 4u * 12u * 12u * 4u);
    std::set<std::string> unique(all.begin(), all.end());
    EXPECT_EQ(unique.size(), all.size());
    EXPECT_TRUE(unique.count("the time is now exactly one in the morning"));
    EXPECT_TRUE(unique.count("the time is now a little after twenty five to twelve pm"));
    EXPECT_TRUE(unique.count("the time is now almost quarter past seven in the afternoon"));
    EXPECT_FALSE(unique.count("the time is now exactly thirteen am"));
}

TEST(Grammar, VocabularyIsTheReportsWords) { EXPECT_EQ(grammar_words(), kVocabulary); }

TEST(Grammar, FiftyFiveSentencesCoverEveryWord) {
    for (std::uint64_t seed : {1ull, 2ull, 7ull, 12345ull}) {
        auto chosen = choose_sentences(55, seed);
        ASSERT_EQ(chosen.size(), 55u);
        std::set<std::string> distinct(chosen.begin(), chosen.end());
        EXPECT_EQ(distinct.size(), 55u) << "seed " << seed;
        std::set<std::string> covered;
        for (const auto& s : chosen)
            for (const auto& w : sentence_words(s)) covered.insert(w);
        for (const auto& w : kVocabulary) EXPECT_TRUE(covered.count(w)) << "'" << w << "' missing, seed " << seed;
    }
}

TEST(Grammar, ChoiceIsSeeded) {
    EXPECT_EQ(choose_sentences(55, 3), choose_sentences(55, 3));
    EXPECT_NE(choose_sentences(55, 3), choose_sentences(55, 4));
}

TEST(Grammar, TooFewSentencesToCoverIsAUsageError) {
    EXPECT_THROW(choose_sentences(0, 1), UsageError);
    EXPECT_THROW(choose_sentences(3, 1), UsageError);
    EXPECT_THROW(choose_sentences(5000, 1), UsageError);
    EXPECT_NO_THROW(choose_sentences(2304, 1));
}

TEST(Grammar, SpokenTextSpellsOutAmPm) {
    EXPECT_EQ(spoken_text("the time is now exactly one am"), "the time is now exactly one a.m.");
    EXPECT_EQ(spoken_text("the time is now almost two pm"), "the time is now almost two p.m.");
    EXPECT_EQ(take_name(0), "take_001");
}
