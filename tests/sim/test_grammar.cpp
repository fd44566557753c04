#include <gtest/gtest.h>

#include <iostream>
#include <map>
#include <set>

#include "core/error.h"
#include "sim/corpus.h"
#include "sim/grammar.h"
#include "tts/festival.h"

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

namespace {

using Pair = std::pair<std::string, std::string>;

// Adjacent phone pairs as synthesis joins them, written here without the code under test:
// runs of the silence "pau" count as one, and pau-pau is no pair.
std::set<Pair> adjacent_pairs(const std::vector<std::string>& festival_phones) {
    std::vector<std::string> phones;
    for (const auto& p : festival_phones)
        if (phones.empty() || !(p == "pau" && phones.back() == "pau")) phones.push_back(p);
    std::set<Pair> out;
    for (size_t i = 1; i < phones.size(); ++i) out.insert({phones[i - 1], phones[i]});
    return out;
}

std::set<std::string> words_of(const std::vector<std::string>& sentences) {
    std::set<std::string> out;
    for (const auto& s : sentences)
        for (const auto& w : sentence_words(s)) out.insert(w);
    return out;
}

}  // namespace

TEST(Grammar, DiphonesOfMergeSilences) {
    const std::set<std::string> want = {"pau-dh", "dh-ax", "ax-pau", "pau-t", "t-pau"};
    EXPECT_EQ(diphones_of({"pau", "dh", "ax", "pau", "pau", "t", "pau"}), want);
    EXPECT_TRUE(diphones_of({"pau"}).empty());
    EXPECT_TRUE(diphones_of({}).empty());
}

// One test for everything that needs Festival's phones of the whole grammar (a few seconds
// per process).
TEST(Grammar, ChosenSentencesContainEveryWordAndDiphone) {
    const auto all = grammar_sentences();
    const auto& phones = grammar_phones();
    ASSERT_EQ(phones.size(), all.size());
    // grammar_phones() is Festival's answer for each sentence, in order (checked on a sample
    // straight from Festival), so the pairs below are Festival's.
    for (size_t i = 0; i < all.size(); i += 97) EXPECT_EQ(phones[i], tts::phones_for(spoken_text(all[i]))) << all[i];
    std::map<std::string, std::set<Pair>> pairs;
    std::set<Pair> grammar;
    for (size_t i = 0; i < all.size(); ++i) {
        pairs[all[i]] = adjacent_pairs(phones[i]);
        grammar.insert(pairs[all[i]].begin(), pairs[all[i]].end());
    }
    ASSERT_GT(grammar.size(), 100u);
    // Cross-word pairs of the grammar, e.g. "exactly one" (iy-w) and "two p.m." (uw-p).
    EXPECT_TRUE(grammar.count({"iy", "w"}));
    EXPECT_TRUE(grammar.count({"uw", "p"}));
    std::set<std::string> as_text;
    for (const auto& [a, b] : grammar) as_text.insert(a + "-" + b);
    EXPECT_EQ(grammar_diphones(), as_text);

    const sim::CorpusOptions defaults;
    for (std::uint64_t seed : {1ull, 2ull, 7ull, 99ull, 12345ull}) {
        const CoverSize size = cover_size(seed);
        ASSERT_GT(size.words, 0);
        EXPECT_LE(size.words, size.diphones);
        EXPECT_LE(size.diphones, defaults.sentences) << "seed " << seed;
        // The default count and exactly the cover both contain every pair and every word.
        for (int count : {defaults.sentences, size.diphones}) {
            const auto chosen = choose_sentences(count, seed);
            ASSERT_EQ(chosen.size(), static_cast<size_t>(count));
            EXPECT_EQ(std::set<std::string>(chosen.begin(), chosen.end()).size(), chosen.size()) << "seed " << seed;
            std::set<Pair> have;
            for (const auto& s : chosen) have.insert(pairs.at(s).begin(), pairs.at(s).end());
            for (const auto& d : grammar)
                EXPECT_TRUE(have.count(d)) << d.first << "-" << d.second << " missing, seed " << seed << ", " << count;
            EXPECT_EQ(words_of(chosen), kVocabulary) << "seed " << seed;
        }
        // The word cover alone has every word; one sentence less is refused.
        EXPECT_EQ(words_of(choose_sentences(size.words, seed)), kVocabulary) << "seed " << seed;
        EXPECT_THROW(choose_sentences(size.words - 1, seed), UsageError);
        std::cout << "seed " << seed << ": " << size.words << " sentences cover the words, " << size.diphones
                  << " every diphone\n";
    }
    // Covering the words alone leaves cross-word diphones out: why the choice goes further.
    std::set<Pair> few;
    for (const auto& s : choose_sentences(cover_size(1).words, 1)) few.insert(pairs.at(s).begin(), pairs.at(s).end());
    EXPECT_LT(few.size(), grammar.size());

    // Seeded, and the count's limits.
    EXPECT_EQ(choose_sentences(55, 3), choose_sentences(55, 3));
    EXPECT_NE(choose_sentences(55, 3), choose_sentences(55, 4));
    EXPECT_THROW(choose_sentences(0, 1), UsageError);
    EXPECT_THROW(choose_sentences(-1, 1), UsageError);
    EXPECT_THROW(choose_sentences(3, 1), UsageError);
    EXPECT_THROW(choose_sentences(2305, 1), UsageError);
    const auto everything = choose_sentences(2304, 1);
    EXPECT_EQ(std::set<std::string>(everything.begin(), everything.end()), std::set<std::string>(all.begin(), all.end()));
}

TEST(Grammar, SpokenTextSpellsOutAmPm) {
    EXPECT_EQ(spoken_text("the time is now exactly one am"), "the time is now exactly one a.m.");
    EXPECT_EQ(spoken_text("the time is now almost two pm"), "the time is now almost two p.m.");
    EXPECT_EQ(take_name(0), "take_001");
}
