#include <gtest/gtest.h>

#include "align/evaluate.h"

using namespace mofrag;

namespace {

// Grammar sentences (sim::grammar_sentences), as sim::spoken_text gives them to Festival.
const std::vector<std::string> kSentences = {
    "the time is now just after twenty past eleven in the morning",
    "the time is now almost quarter to three p.m.",
    "the time is now exactly five past one in the afternoon",
    "the time is now a little after twenty five to seven a.m.",
};

void expect_goals(const align::AccuracyReport& r, double within20, double within40) {
    SCOPED_TRACE(r.to_json().dump(1));
    EXPECT_EQ(r.length_mismatches, 0);
    EXPECT_GE(r.boundaries, 100);
    EXPECT_GE(r.within_20ms, within20);
    EXPECT_GE(r.within_40ms, within40);
    EXPECT_EQ(r.false_flags, 0);
    EXPECT_EQ(r.wrong_flagged, r.wrong_takes);
    EXPECT_EQ(r.wrong_takes, static_cast<int>(kSentences.size()));
}

}  // namespace

// The truth is Festival's own phone end times for the recording it spoke (another stretch,
// silence before and after, faint noise); the reference is rendered again by label().
TEST(AlignAccuracy, DefaultVoice) {
    align::AccuracyOptions o;
    o.sentences = kSentences;
    o.seed = 5;
    expect_goals(align::evaluate_accuracy(o), 0.80, 0.95);
}

TEST(AlignAccuracy, SltHtsVoice) {
    align::AccuracyOptions o;
    o.sentences = kSentences;
    o.seed = 6;
    o.recording_voice = o.reference_voice = "cmu_us_slt_arctic_hts";
    expect_goals(align::evaluate_accuracy(o), 0.70, 0.90);
}
