#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>

#include <nlohmann/json.hpp>

#include "core/error.h"
#include "replay/c3d.h"
#include "replay/textgrid.h"
#include "replay/trc.h"
#include "synth/realism.h"
#include "tests/support/test_support.h"

using namespace mofrag;
using namespace mofrag::synth;

namespace {

// Ground truth: a speech-like aperture (a few incommensurate syllable-rate components), mm.
double truth_mm(double t) {
    constexpr double pi = std::numbers::pi;
    return 12 + 4 * std::sin(2 * pi * 3.1 * t) + 2.5 * std::sin(2 * pi * 5.3 * t + 1) + 1.5 * std::sin(2 * pi * 1.7 * t + 2);
}

const std::vector<std::string> kWords{"the", "birch", "canoe", "slid", "on", "the", "smooth", "planks"};

// Words tiling [start, start + Σ durations) with the given durations, s.
std::vector<WordSegment> tile(const std::vector<double>& dur, double start, std::vector<std::string> labels = kWords) {
    std::vector<WordSegment> w;
    double t = start;
    for (size_t i = 0; i < dur.size(); ++i) {
        w.push_back({labels[i], t, t + dur[i]});
        t += dur[i];
    }
    return w;
}

const std::vector<double> kRefDur{0.07, 0.35, 0.34, 0.38, 0.18, 0.06, 0.34, 0.49};
const std::vector<double> kTakeDur{0.11, 0.29, 0.41, 0.30, 0.25, 0.09, 0.28, 0.60};

// The time on `from`'s timeline of time t on `to`'s: linear within each word.
double map_time(const std::vector<WordSegment>& to, const std::vector<WordSegment>& from, double t) {
    for (size_t i = 0; i < to.size(); ++i)
        if (t <= to[i].end_s || i + 1 == to.size()) {
            const double u = (t - to[i].start_s) / to[i].duration();
            return from[i].start_s + u * from[i].duration();
        }
    return t;
}

ApertureCurve curve(double rate_hz, double duration_s, const std::function<double(double)>& f) {
    ApertureCurve c;
    for (int n = 0; n / rate_hz < duration_s; ++n) {
        c.time_s.push_back(n / rate_hz);
        c.value_mm.push_back(f(n / rate_hz));
    }
    return c;
}

struct Pair {
    std::vector<WordSegment> ref_words = tile(kRefDur, 0.20), take_words = tile(kTakeDur, 0.35);
    ApertureCurve ref = curve(100, 2.8, truth_mm);
};

}  // namespace

TEST(Realism, TimeWarpedByWordBoundariesGivesOne) {
    // The take says the same sentence at other word durations, with its aperture in other
    // units (offset and scale, as another sensor placement): r must be 1.
    Pair p;
    const auto take = curve(120, 3.0, [&](double tau) {
        return 3 + 0.5 * truth_mm(map_time(p.take_words, p.ref_words, tau));
    });
    const RealismScore s = realism(p.ref, p.ref_words, take, p.take_words);
    EXPECT_EQ(s.words_matched, 8);
    EXPECT_GT(s.r, 0.999);
    EXPECT_NEAR(s.best_lag_s, 0.0, 0.011);
    EXPECT_NEAR(s.span_reference_s, 2.21, 1e-9);
    EXPECT_NEAR(s.span_take_s, 2.33, 1e-9);
    EXPECT_NEAR(s.reference_mean_mm, 12, 1.0);
    EXPECT_NEAR(s.take_mean_mm, 3 + 0.5 * s.reference_mean_mm, 0.05);
}

TEST(Realism, WordsMatchWithoutCaseOrPunctuation) {
    Pair p;
    auto upper = p.take_words;
    for (auto& w : upper) {
        std::string s = w.label;
        std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return static_cast<char>(std::toupper(c)); });
        w.label = s;
    }
    upper.back().label += ".";
    const auto take = curve(120, 3.0, [&](double tau) { return truth_mm(map_time(p.take_words, p.ref_words, tau)); });
    const RealismScore s = realism(p.ref, p.ref_words, take, upper);
    EXPECT_EQ(s.words_matched, 8);
    EXPECT_GT(s.r, 0.999);
    EXPECT_EQ(normalised_word("DON'T,"), "don't");
}

TEST(Realism, WithoutTheWordMapTheSameMotionScoresLower) {
    // The same warped take, but its words claimed to be where the reference's are: the
    // timelines are then mapped wrongly and r drops well below 1.
    Pair p;
    const auto take = curve(120, 3.0, [&](double tau) { return truth_mm(map_time(p.take_words, p.ref_words, tau)); });
    const RealismScore s = realism(p.ref, p.ref_words, take, p.ref_words);
    EXPECT_LT(s.r, 0.8);
}

TEST(Realism, ShuffledWordsScoreLow) {
    // The take's words carry the motion of other words of the reference (a seeded
    // permutation): r near 0.
    Pair p;
    std::vector<size_t> order(kWords.size());
    for (size_t i = 0; i < order.size(); ++i) order[i] = i;
    std::mt19937 rng(7);
    std::shuffle(order.begin(), order.end(), rng);
    const auto take = curve(120, 3.0, [&](double tau) {
        for (size_t i = 0; i < p.take_words.size(); ++i)
            if (tau <= p.take_words[i].end_s) {
                const double u = std::clamp((tau - p.take_words[i].start_s) / p.take_words[i].duration(), 0.0, 1.0);
                const auto& src = p.ref_words[order[i]];
                return truth_mm(src.start_s + u * src.duration());
            }
        return truth_mm(0);
    });
    const RealismScore s = realism(p.ref, p.ref_words, take, p.take_words);
    EXPECT_LT(std::abs(s.r), 0.4) << s.r;
}

TEST(Realism, ConstantLagIsFound) {
    // The take's motion 60 ms later than its word labels say: r below 1 at no shift, the
    // best lag is +60 ms with r back at 1.
    Pair p;
    const auto take = curve(120, 3.0, [&](double tau) { return truth_mm(map_time(p.take_words, p.ref_words, tau - 0.06)); });
    const RealismScore s = realism(p.ref, p.ref_words, take, p.take_words);
    EXPECT_LT(s.r, 0.97);
    EXPECT_NEAR(s.best_lag_s, 0.06, 0.011);
    EXPECT_GT(s.r_best_lag, 0.995);
}

TEST(Realism, TooFewMatchedWordsIsAnError) {
    Pair p;
    auto other = tile(kTakeDur, 0.35, {"glue", "the", "sheet", "to", "a", "dark", "blue", "background"});
    other[1].label = "x";
    EXPECT_THROW(realism(p.ref, p.ref_words, p.ref, other), Error);
    RealismOptions bad;
    bad.rate_hz = 0;
    EXPECT_THROW(realism(p.ref, p.ref_words, p.ref, p.ref_words, bad), UsageError);
}

TEST(Realism, ApertureIsTheMidlineDistanceOverSeenFrames) {
    Take t;
    t.layout = MarkerLayout::from_names({"UL1", "X", "LL1"});
    t.rate_hz = 50;
    for (int n = 0; n < 4; ++n) {
        MarkerFrame f(3);
        f.set(0, Eigen::Vector3d(1, 10, 2));
        f.set(1, Eigen::Vector3d(0, 0, 0));
        if (n != 2) f.set(2, Eigen::Vector3d(1 + 3, 10 - 4 * (n + 1), 2));  // 3-4-5 scaled
        t.frames.push_back(f);
    }
    const auto c = lip_aperture(t, "UL1", "LL1");
    ASSERT_EQ(c.time_s.size(), 3u);  // frame 2 has LL1 occluded
    EXPECT_DOUBLE_EQ(c.time_s[2], 3 / 50.0);
    EXPECT_NEAR(c.value_mm[0], 5, 1e-12);
    EXPECT_NEAR(c.value_mm[1], std::hypot(3, 8), 1e-12);
    EXPECT_NEAR(c.value_mm[2], std::hypot(3, 16), 1e-12);
    EXPECT_THROW(lip_aperture(t, "UL", "LL"), Error);
    EXPECT_EQ(lip_marker_pair(t, {{"UL", "LL"}, {"UL1", "LL1"}}), std::make_pair(std::string("UL1"), std::string("LL1")));
    EXPECT_FALSE(lip_marker_pair(t, {{"UL", "LL"}}));
}

namespace {

// A take of two markers whose distance follows `f` (t in s), mm.
Take aperture_take(const std::vector<std::string>& names, double rate_hz, double duration_s,
                   const std::function<double(double)>& f) {
    Take t;
    t.layout = MarkerLayout::from_names(names);
    t.rate_hz = rate_hz;
    for (int n = 0; n / rate_hz < duration_s; ++n) {
        MarkerFrame f2(2);
        f2.index = n;
        f2.set(0, Eigen::Vector3d(5, 0, 8));
        f2.set(1, Eigen::Vector3d(5, 0, 8 - f(n / rate_hz)));
        t.frames.push_back(f2);
    }
    return t;
}

}  // namespace

TEST(RealismCli, RealSpeakerFilesAgainstATakeGiveOne) {
    // A reference as scripts/ema_convert writes it (TRC with UL / LL, TextGrid of upper-case
    // words) against a take with the actor's midline markers (C3D, TextGrid beside it).
    Pair p;
    const auto dir = test::temp_dir("realism");
    std::vector<WordSegment> upper = p.ref_words;
    for (auto& w : upper)
        for (auto& c : w.label) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
    replay::write_trc(dir / "ref.trc", aperture_take({"UL", "LL"}, 100, 2.8, truth_mm));
    replay::write_textgrid(dir / "ref_words.TextGrid", replay::textgrid_from_segments({}, upper, 2.8));
    replay::write_c3d(dir / "take.c3d", aperture_take({"UL1", "LL1"}, 120, 3.0, [&](double tau) {
                          return 2 * truth_mm(map_time(p.take_words, p.ref_words, tau));
                      }));
    replay::write_textgrid(dir / "take.TextGrid", replay::textgrid_from_segments({}, p.take_words, 3.0));
    const std::string cmd = test::mofrag_binary().string() + " realism --reference " + (dir / "ref.trc").string() +
                            " --reference-words " + (dir / "ref_words.TextGrid").string() + " --take " +
                            (dir / "take.c3d").string();
    auto r = test::run_command(cmd + " --json");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const auto j = nlohmann::json::parse(r.out);
    EXPECT_GT(j["r"].get<double>(), 0.999);
    EXPECT_EQ(j["words_matched"].get<int>(), 8);

    // The lips named explicitly the wrong way round: the same r (a distance).
    r = test::run_command(cmd + " --take-markers LL1,UL1 --json");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_GT(nlohmann::json::parse(r.out)["r"].get<double>(), 0.999);

    // A marker the take does not have: one line naming it, exit 1; a bad pair: usage, exit 2.
    r = test::run_command(cmd + " --take-markers UL9,LL1");
    EXPECT_EQ(r.exit_code, 1);
    EXPECT_NE(r.err.find("mofrag: "), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("UL9"), std::string::npos) << r.err;
    r = test::run_command(cmd + " --take-markers UL1");
    EXPECT_EQ(r.exit_code, 2) << r.err;
    // No words beside the reference and none given: exit 1, saying so.
    r = test::run_command(test::mofrag_binary().string() + " realism --reference " + (dir / "ref.trc").string() +
                          " --take " + (dir / "take.c3d").string());
    EXPECT_EQ(r.exit_code, 1);
    EXPECT_NE(r.err.find("no word labels"), std::string::npos) << r.err;
}
