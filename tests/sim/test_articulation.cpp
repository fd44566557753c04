#include <gtest/gtest.h>

#include <cmath>
#include <iostream>

#include "core/error.h"
#include "sim/articulation.h"
#include "sim/face_rig.h"

using namespace mofrag;
using namespace mofrag::sim;

namespace {

int channel(const std::string& n) {
    const auto& ch = articulation_channels();
    for (size_t i = 0; i < ch.size(); ++i)
        if (ch[i] == n) return static_cast<int>(i);
    ADD_FAILURE() << "no channel " << n;
    return 0;
}

// Phones laid end to end with the given durations (s).
std::vector<PhoneSegment> seq(const std::vector<std::pair<std::string, double>>& p) {
    std::vector<PhoneSegment> out;
    double t = 0;
    for (const auto& [name, d] : p) {
        out.push_back({name, t, t + d});
        t += d;
    }
    return out;
}

double centre(const std::vector<PhoneSegment>& s, size_t i) { return 0.5 * (s[i].start_s + s[i].end_s); }

ActorStyle neutral_style() {
    ActorStyle s;
    s.timing_jitter_s = 0;
    return s;
}

Eigen::MatrixXd run(const std::vector<PhoneSegment>& s, const ActorStyle& st = neutral_style()) {
    const double rate = 120;
    return articulate(s, {}, rate, static_cast<std::int64_t>(std::ceil(s.back().end_s * rate)), st);
}

std::int64_t frame_at(double t) { return static_cast<std::int64_t>(std::llround(t * 120)); }

/// The lip gap UL1–LL1 (mm) on rig `r` at frame `f` of the articulation channels `W`.
double lip_gap(const FaceRig& r, const Eigen::MatrixXd& W, std::int64_t f) {
    const auto& ch = articulation_channels();
    ArkitWeights w;
    for (size_t c = 0; c < ch.size(); ++c) w[ch[c]] = W(f, static_cast<Eigen::Index>(c));
    const Positions P = marker_positions(r, w);
    return (P.row(*r.layout.index_of("UL1")) - P.row(*r.layout.index_of("LL1"))).norm();
}

}  // namespace

TEST(Articulation, TableCoversTheRadioPhoneSet) {
    // The radio phone set of kal_diphone (festival/lib/radio_phones.scm).
    for (const char* p : {"aa", "ae", "ah", "ao", "aw", "ax", "axr", "ay", "b", "ch", "d", "dh", "dx", "eh", "el",
                          "em", "en", "er", "ey", "f", "g", "hh", "hv", "ih", "iy", "jh", "k", "l", "m", "n", "nx",
                          "ng", "ow", "oy", "p", "r", "s", "sh", "t", "th", "uh", "uw", "v", "w", "y", "z", "zh",
                          "pau", "h#", "brth"})
        EXPECT_TRUE(phone_target(p)) << p;
    // ARPAbet with stress and mrpa spellings.
    EXPECT_EQ(phone_target("UW1")->phone, "uw");
    EXPECT_DOUBLE_EQ(phone_target("uu")->pucker, phone_target("uw")->pucker);
    EXPECT_DOUBLE_EQ(phone_target("@")->jaw, phone_target("ax")->jaw);
    EXPECT_DOUBLE_EQ(phone_target("#")->seal, phone_target("pau")->seal);
    EXPECT_FALSE(phone_target("xx"));
}

TEST(Articulation, ClassesAskForTheRightArticulators) {
    for (const char* p : {"p", "b", "m"}) EXPECT_EQ(phone_target(p)->seal, 1.0) << p;
    for (const char* p : {"f", "v"}) EXPECT_GT(phone_target(p)->roll_lower, 0.3) << p;
    for (const char* p : {"uw", "ow", "w", "r"}) EXPECT_GT(phone_target(p)->pucker, 0.3) << p;
    for (const char* p : {"iy", "ih"}) EXPECT_GT(phone_target(p)->smile, 0.3) << p;
    EXPECT_GT(phone_target("aa")->jaw, phone_target("iy")->jaw + 0.3);
}

TEST(Articulation, BilabialsCloseTheLipsOnTheRig) {
    // On the rig itself: the lip gap (UL1–LL1) shrinks to rest during m / b and opens on aa.
    const FaceRig r = procedural_rig();
    auto s = seq({{"pau", 0.2}, {"aa", 0.18}, {"m", 0.08}, {"aa", 0.18}, {"b", 0.07}, {"aa", 0.2}, {"pau", 0.2}});
    Eigen::MatrixXd W = run(s);
    auto gap = [&](std::int64_t f) { return lip_gap(r, W, f); };
    const double rest = (marker_positions(r, {}).row(*r.layout.index_of("UL1")) -
                         marker_positions(r, {}).row(*r.layout.index_of("LL1"))).norm();
    for (size_t i : {2u, 4u}) EXPECT_LT(gap(frame_at(centre(s, i))), rest + 1.5) << s[i].label;
    for (size_t i : {1u, 3u, 5u}) EXPECT_GT(gap(frame_at(centre(s, i))), rest + 6.0) << s[i].label;
    // mouthClose never exceeds jawOpen (ARKit convention).
    for (Eigen::Index f = 0; f < W.rows(); ++f) EXPECT_LE(W(f, channel("mouthClose")), W(f, channel("jawOpen")) + 1e-12);
}

TEST(Articulation, RoundingIsAnticipatedAcrossConsonants) {
    // "s t uw" against "s t iy": the lips are already rounding during s and t before uw.
    auto a = seq({{"pau", 0.25}, {"s", 0.09}, {"t", 0.07}, {"uw", 0.2}, {"pau", 0.25}});
    auto b = seq({{"pau", 0.25}, {"s", 0.09}, {"t", 0.07}, {"iy", 0.2}, {"pau", 0.25}});
    Eigen::MatrixXd A = run(a), B = run(b);
    const int pk = channel("mouthPucker");
    EXPECT_GT(A(frame_at(centre(a, 2)), pk), B(frame_at(centre(b, 2)), pk) + 0.15);
    EXPECT_GT(A(frame_at(centre(a, 1)), pk), B(frame_at(centre(b, 1)), pk) + 0.05);
    EXPECT_GT(A(frame_at(centre(a, 3)), pk), 0.4);
    // The same consonant differs with its context: spreading during t before iy.
    const int sm = channel("mouthSmile_L");
    EXPECT_GT(B(frame_at(centre(b, 2)), sm), A(frame_at(centre(a, 2)), sm) + 0.05);
}

TEST(Articulation, ArticulatorsMoveSmoothlyWithTensOfMillisecondsDynamics) {
    auto s = seq({{"pau", 0.5}, {"aa", 0.6}, {"pau", 0.5}});
    Eigen::MatrixXd W = run(s);
    const int jaw = channel("jawOpen");
    const double lo = W(frame_at(0.3), jaw), hi = W(frame_at(0.8), jaw);
    ASSERT_GT(hi - lo, 0.3);
    // 10–90 % rise time of the jaw into the vowel.
    std::int64_t f10 = -1, f90 = -1;
    for (std::int64_t f = frame_at(0.2); f < frame_at(0.9); ++f) {
        double x = (W(f, jaw) - lo) / (hi - lo);
        if (f10 < 0 && x > 0.1) f10 = f;
        if (f90 < 0 && x > 0.9) f90 = f;
    }
    ASSERT_GE(f10, 0);
    ASSERT_GE(f90, 0);
    const double rise = static_cast<double>(f90 - f10) / 120;
    EXPECT_GT(rise, 0.04);
    EXPECT_LT(rise, 0.4);
    // No jumps: the largest frame-to-frame change is a small part of the swing.
    double step = 0;
    for (Eigen::Index f = 1; f < W.rows(); ++f) step = std::max(step, (W.row(f) - W.row(f - 1)).cwiseAbs().maxCoeff());
    EXPECT_LT(step, 0.12);
    EXPECT_GE(W.minCoeff(), 0.0);
    EXPECT_LE(W.maxCoeff(), 1.0);
}

TEST(Articulation, StyleIsSeededAndChangesTheMotion) {
    ActorStyle a = sample_style(5), b = sample_style(5), c = sample_style(6);
    EXPECT_EQ(a.duration_stretch, b.duration_stretch);
    EXPECT_EQ(a.seed, b.seed);
    EXPECT_NE(a.seed, c.seed);
    EXPECT_GT(a.duration_stretch, 0.8);
    EXPECT_LT(a.duration_stretch, 1.25);
    auto s = seq({{"pau", 0.2}, {"w", 0.08}, {"ah", 0.12}, {"n", 0.07}, {"pau", 0.2}});
    EXPECT_EQ(run(s, a), run(s, b));
    EXPECT_GT((run(s, a) - run(s, c)).cwiseAbs().maxCoeff(), 0.01);
}

TEST(Articulation, UnknownPhoneIsAnError) {
    EXPECT_THROW(run(seq({{"pau", 0.2}, {"qq", 0.1}})), Error);
}

TEST(Articulation, LipsPartFasterThanTheyClose) {
    // A bilabial between open vowels, on the rig: the lip gap (UL1–LL1) opens after the
    // release faster than it closed into the stop (the release is pushed by the air pressure
    // behind the closure and by the lower lip's own depressors, ahead of the jaw), so the
    // 90→10 % closing takes longer than the 10→90 % opening.
    const FaceRig r = procedural_rig();
    auto s = seq({{"pau", 0.25}, {"aa", 0.2}, {"b", 0.08}, {"aa", 0.2}, {"pau", 0.25}});
    Eigen::MatrixXd W = run(s);
    auto gap = [&](std::int64_t f) { return lip_gap(r, W, f); };
    const std::int64_t fb = frame_at(centre(s, 2));
    const double closed = gap(fb), before = gap(frame_at(centre(s, 1))), after = gap(frame_at(centre(s, 3)));
    ASSERT_GT(before - closed, 4.0);
    ASSERT_GT(after - closed, 4.0);
    auto level = [&](std::int64_t f, double open) { return (gap(f) - closed) / (open - closed); };
    std::int64_t c90 = fb, c10 = fb, o10 = fb, o90 = fb;
    while (c10 > 0 && level(c10, before) < 0.1) --c10;
    while (c90 > 0 && level(c90, before) < 0.9) --c90;
    while (o10 < W.rows() - 1 && level(o10, after) < 0.1) ++o10;
    while (o90 < W.rows() - 1 && level(o90, after) < 0.9) ++o90;
    const double closing_s = static_cast<double>(c10 - c90) / 120, opening_s = static_cast<double>(o90 - o10) / 120;
    std::cout << "[ measure  ] lip closing " << 1000 * closing_s << " ms, opening " << 1000 * opening_s << " ms\n";
    EXPECT_GT(closing_s, 0.0);
    // With the seal opening as fast as it closes, the opening took 58 ms against 50 ms closing.
    EXPECT_LT(opening_s, 0.9 * closing_s);
}
