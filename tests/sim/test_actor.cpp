#include <gtest/gtest.h>

#include <set>

#include "core/error.h"
#include "sim/actor.h"
#include "sim/grammar.h"
#include "sim/detail/perform.h"
#include "tts/festival.h"

using namespace mofrag;
using namespace mofrag::sim;

namespace {

const FaceRig& rig() {
    static const FaceRig r = procedural_rig();
    return r;
}

ActorOptions clean_options() {
    ActorOptions o;
    o.capture.noise_mm = 0;
    o.capture.spike_rate = 0;
    o.capture.swap_rate = 0;
    o.capture.gap_rate_hz = 0;
    return o;
}

const char* kSentence = "the time is now almost ten past two pm";

}  // namespace

TEST(Actor, PhoneTiersAreFestivalsSegments) {
    const ActorStyle st = sample_style(11);
    SimTake t = perform_sentence(rig(), kSentence, st);
    // Festival asked directly, at the take's speaking rate.
    tts::SpeakOptions so;
    so.duration_stretch = st.duration_stretch;
    tts::Utterance u = tts::speak("the time is now almost ten past two p.m.", so);
    ASSERT_EQ(t.capture.phones.size(), u.phones.size());
    for (size_t i = 0; i < u.phones.size(); ++i) {
        EXPECT_EQ(t.capture.phones[i].label, u.phones[i].label) << i;
        EXPECT_NEAR(t.capture.phones[i].start_s, u.phones[i].start_s, 1e-9) << i;
        EXPECT_NEAR(t.capture.phones[i].end_s, u.phones[i].end_s, 1e-9) << i;
    }
    EXPECT_EQ(t.truth.phones, t.capture.phones);
    std::vector<std::string> words;
    for (const auto& w : t.capture.words) words.push_back(w.label);
    EXPECT_EQ(words, sentence_words(kSentence));  // "p.m." spoken as two letters, one word
    // Audio, phones and motion cover the same time.
    ASSERT_TRUE(t.capture.audio);
    EXPECT_EQ(t.capture.audio->samples.size(), u.audio.samples.size());
    EXPECT_NEAR(t.capture.duration_s(), u.audio.duration_s(), 1.0 / 120 + 1e-9);
    EXPECT_EQ(t.weights.rows(), t.capture.frame_count());
    EXPECT_EQ(t.truth.frame_count(), t.capture.frame_count());
    EXPECT_DOUBLE_EQ(t.capture.rate_hz, 120);
}

TEST(Actor, SpeakingRateStretchesAudioPhonesAndMotionTogether) {
    ActorStyle slow = sample_style(3), fast = slow;
    slow.duration_stretch = 1.2;
    fast.duration_stretch = 0.85;
    SimTake a = perform_sentence(rig(), kSentence, slow), b = perform_sentence(rig(), kSentence, fast);
    const double ratio = a.capture.phones.back().start_s / b.capture.phones.back().start_s;
    EXPECT_NEAR(ratio, 1.2 / 0.85, 0.15);
    EXPECT_GT(a.capture.frame_count(), b.capture.frame_count());
}

TEST(Actor, JigMarkersAreRigid) {
    SimTake t = perform_sentence(rig(), kSentence, sample_style(4), clean_options());
    const auto jig = rig().layout.indices_in(MarkerGroup::Jig);
    ASSERT_EQ(jig.size(), 7u);
    double worst_truth = 0, worst_capture = 0, moved = 0;
    const auto& f0 = t.capture.frames.front();
    for (size_t f = 0; f < t.truth.frames.size(); ++f) {
        const auto& tf = t.truth.frames[f];
        const auto& cf = t.capture.frames[f];
        for (size_t a = 0; a < jig.size(); ++a) {
            worst_truth = std::max(worst_truth, (tf.P.row(jig[a]) - rig().jig_rest.row(static_cast<Eigen::Index>(a))).norm());
            moved = std::max(moved, (cf.P.row(jig[a]) - f0.P.row(jig[a])).norm());
            for (size_t b = a + 1; b < jig.size(); ++b) {
                const double d0 = (rig().jig_rest.row(static_cast<Eigen::Index>(a)) - rig().jig_rest.row(static_cast<Eigen::Index>(b))).norm();
                worst_capture = std::max(worst_capture, std::abs((cf.P.row(jig[a]) - cf.P.row(jig[b])).norm() - d0));
            }
        }
    }
    EXPECT_LT(worst_truth, 1e-6);
    EXPECT_LT(worst_capture, 1e-6);
    EXPECT_GT(moved, 1.0);  // the head does move in capture space
}

TEST(Actor, CaptureIsTruthMovedByTheHeadPose) {
    SimTake t = perform_sentence(rig(), kSentence, sample_style(5), clean_options());
    double worst = 0;
    for (size_t f = 0; f < t.truth.frames.size(); ++f) {
        const Eigen::Matrix4d& T = t.head_pose[f];
        for (int i = 0; i < rig().layout.size(); ++i) {
            Eigen::Vector4d p;
            p << t.truth.frames[f].P.row(i).transpose(), 1;
            worst = std::max(worst, ((T * p).head<3>() - t.capture.frames[f].P.row(i).transpose()).norm());
        }
        // A rigid transform: orthonormal rotation part.
        EXPECT_LT((T.topLeftCorner<3, 3>() * T.topLeftCorner<3, 3>().transpose() - Eigen::Matrix3d::Identity()).norm(), 1e-12);
    }
    EXPECT_LT(worst, 1e-9);
}

TEST(Actor, MotionIsContinuousApartFromInjectedSpikes) {
    ActorOptions o;
    o.capture.spike_rate = 1e-3;  // enough spikes and swaps to see them
    o.capture.swap_rate = 5e-4;
    SimTake t = perform_sentence(rig(), "the time is now a little after quarter to eleven in the afternoon", sample_style(6), o);
    std::set<std::pair<int, std::int64_t>> injected;
    int spikes = 0;
    for (const auto& i : t.imperfections) {
        if (i.kind == Imperfection::Kind::Gap) continue;
        spikes += i.kind == Imperfection::Kind::Spike;
        for (int m : {i.marker, i.other})
            if (m >= 0) injected.insert({m, i.frame});
    }
    ASSERT_GT(spikes, 3);
    // Lips move at most a few hundred mm/s: ≤ 3.5 mm a frame at 120 Hz, plus noise.
    const double truth_bound = 3.5, capture_bound = truth_bound + 8 * o.capture.noise_mm;
    double worst_truth = 0, worst_capture = 0;
    int jumps_at_spikes = 0;
    for (size_t f = 1; f < t.capture.frames.size(); ++f) {
        const auto &a = t.capture.frames[f - 1], &b = t.capture.frames[f];
        for (int i = 0; i < rig().layout.size(); ++i) {
            worst_truth = std::max(worst_truth, (t.truth.frames[f].P.row(i) - t.truth.frames[f - 1].P.row(i)).norm());
            if (!a.valid(i) || !b.valid(i)) continue;
            const double d = (b.P.row(i) - a.P.row(i)).norm();
            const std::int64_t fi = static_cast<std::int64_t>(f);
            if (injected.count({i, fi}) || injected.count({i, fi - 1})) {
                jumps_at_spikes += d > capture_bound;
                continue;
            }
            worst_capture = std::max(worst_capture, d);
        }
    }
    EXPECT_LT(worst_truth, truth_bound);
    EXPECT_LT(worst_capture, capture_bound);
    EXPECT_GT(jumps_at_spikes, 0);
}

TEST(Actor, GapsAreShortAndOnLipsAndCheeks) {
    ActorOptions o;
    o.capture.gap_rate_hz = 1.0;
    SimTake t = perform_sentence(rig(), kSentence, sample_style(7), o);
    int gaps = 0;
    for (const auto& i : t.imperfections) {
        if (i.kind != Imperfection::Kind::Gap) continue;
        ++gaps;
        const MarkerGroup g = rig().layout[i.marker].group;
        EXPECT_TRUE(g == MarkerGroup::LipUpper || g == MarkerGroup::LipLower || g == MarkerGroup::Cheek);
        EXPECT_GE(i.frames, 1);  // 2–40, cut short only by the end of the take
        EXPECT_LE(i.frames, 40);
        for (std::int64_t f = i.frame; f < i.frame + i.frames; ++f)
            EXPECT_FALSE(t.capture.frames[static_cast<size_t>(f)].valid(i.marker));
    }
    EXPECT_GT(gaps, 5);
    for (const auto& f : t.truth.frames) EXPECT_EQ(f.valid_count(), f.size());
}

TEST(Actor, TwoTakesOfOneSentenceDiffer) {
    SimTake a = perform_sentence(rig(), kSentence, sample_style(21));
    SimTake b = perform_sentence(rig(), kSentence, sample_style(22));
    const size_t n = std::min(a.truth.frames.size(), b.truth.frames.size());
    double diff = 0;
    for (size_t f = 0; f < n; ++f) diff = std::max(diff, (a.truth.frames[f].P - b.truth.frames[f].P).cwiseAbs().maxCoeff());
    EXPECT_GT(diff, 0.5);
    SimTake c = perform_sentence(rig(), kSentence, sample_style(21));
    ASSERT_EQ(c.capture.frames.size(), a.capture.frames.size());
    for (size_t f = 0; f < a.capture.frames.size(); ++f) ASSERT_EQ(c.capture.frames[f].P, a.capture.frames[f].P);
    EXPECT_EQ(c.weights, a.weights);
}

TEST(Actor, UnspeakablePromptIsAClearError) {
    for (const char* bad : {"", "   "}) {
        try {
            perform_sentence(rig(), bad, sample_style(1));
            FAIL() << "no error for '" << bad << "'";
        } catch (const Error& e) {
            EXPECT_NE(std::string(e.what()).find("Festival cannot speak"), std::string::npos) << e.what();
        }
    }
}

TEST(Actor, FestivalPhoneSetHasTargets) {
    for (const auto& p : tts::phone_set()) EXPECT_TRUE(phone_target(p)) << p;
}

TEST(Actor, WordsAreMergedOnlyWhenTheySpellTheText) {
    std::vector<WordSegment> spoken = {{"one", 0, 0.3}, {"a", 0.3, 0.5}, {"m", 0.5, 0.7}};
    auto merged = merge_words(spoken, {"one", "am"});
    ASSERT_EQ(merged.size(), 2u);
    EXPECT_EQ(merged[1], (WordSegment{"am", 0.3, 0.7}));
    EXPECT_EQ(merge_words(spoken, {"one", "pm"}), spoken);
}
