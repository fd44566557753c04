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
    // Boundaries are matched to the nearest written one, so extra phones must stay rare: a
    // pause the aligner finds where Festival wrote none, at most in every other sentence.
    EXPECT_LE(r.length_mismatches, static_cast<int>(kSentences.size()) / 2);
    EXPECT_GE(r.boundaries, 100);
    EXPECT_GE(r.within_20ms, within20);
    EXPECT_GE(r.within_40ms, within40);
    EXPECT_EQ(r.false_flags, 0);
    EXPECT_EQ(r.wrong_flagged, r.wrong_takes);
    EXPECT_EQ(r.wrong_takes, static_cast<int>(kSentences.size()));
}

}  // namespace

// The truth is Festival's own phone end times for the recording it spoke (another stretch,
// silence before and after, faint noise); the reference is rendered again by label(). The
// default aligner recognises Festival's own voice (close to the rendering) and takes the
// warp's boundaries, which follow it more closely than the acoustic model's.
TEST(AlignAccuracy, DefaultVoice) {
    align::AccuracyOptions o;
    o.sentences = kSentences;
    o.seed = 5;
    expect_goals(align::evaluate_accuracy(o), 0.95, 0.99);
}

TEST(AlignAccuracy, SltHtsVoice) {
    align::AccuracyOptions o;
    o.sentences = kSentences;
    o.seed = 6;
    o.recording_voice = o.reference_voice = "cmu_us_slt_arctic_hts";
    expect_goals(align::evaluate_accuracy(o), 0.95, 0.99);
}

// Recordings of a real speaker (CMU ARCTIC, slt; tests/data/real_speech/SOURCE.md) against
// their published phone labels: each published boundary is matched to the nearest boundary
// label() writes. Alignment by synthesis puts 47–49% of them within 20 ms and 72% within 40 ms.
TEST(AlignAccuracy, RealSpeech) {
    const auto recordings = align::real_recordings(MOFRAG_REAL_SPEECH_DIR);
    ASSERT_GE(recordings.size(), 2u);
    std::vector<double> all;
    for (const auto& r : recordings) {
        const auto res = align::evaluate_recording(r);
        SCOPED_TRACE(res.to_json().dump());
        EXPECT_FALSE(res.flagged) << res.reason;
        EXPECT_GE(res.score.boundaries, 30);
        EXPECT_GE(res.score.within_20ms, 0.65);
        EXPECT_GE(res.score.within_40ms, 0.93);
        all.insert(all.end(), res.errors_ms.begin(), res.errors_ms.end());
    }
    const auto pooled = align::boundary_score(all);
    EXPECT_GE(pooled.within_20ms, 0.70);
    EXPECT_GE(pooled.within_40ms, 0.95);
    EXPECT_LE(pooled.mean_error_ms, 16.0);
}

// Alignment by synthesis stays available: on Festival's own voice it is the more precise.
TEST(AlignAccuracy, DefaultVoiceBySynthesis) {
    align::AccuracyOptions o;
    o.sentences = kSentences;
    o.seed = 5;
    o.label.aligner = align::Aligner::Synthesis;
    expect_goals(align::evaluate_accuracy(o), 0.90, 0.97);
}
