#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

#include "core/error.h"
#include "synth/blend.h"
#include "synth/phones.h"
#include "synth/rbf.h"
#include "synth/synthesize.h"
#include "synth/synthetic_corpus.h"
#include "synth/warp.h"

using namespace mofrag;
using namespace mofrag::synth;

namespace {

tts::Utterance utterance_of(const CorpusTake& t) {
    tts::Utterance u;
    u.text = t.text;
    u.phones = t.phones;
    u.words = t.words;
    return u;
}

Eigen::MatrixXd motion_of(const Take& take) {
    Eigen::MatrixXd X(take.frame_count(), 3 * take.marker_count());
    for (int n = 0; n < take.frame_count(); ++n)
        for (int i = 0; i < take.marker_count(); ++i)
            X.block<1, 3>(n, 3 * i) = take.frames[static_cast<size_t>(n)].P.row(i);
    return X;
}

double rms(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
    return std::sqrt((a - b).squaredNorm() / static_cast<double>(a.size()));
}

}  // namespace

TEST(TimeWarp, MapsPhoneBoundariesExactly) {
    const std::vector<double> s{0.0, 0.11, 0.23, 0.41, 0.5};
    const std::vector<double> t{1.0, 1.05, 1.31, 1.33, 1.9};
    const TimeWarp w(s, t);
    for (size_t k = 0; k < s.size(); ++k) {
        EXPECT_EQ(w.to_target(s[k]), t[k]);
        EXPECT_EQ(w.to_source(t[k]), s[k]);
    }
    // Linear inside pieces, extrapolated with the end slopes, inverse consistent.
    EXPECT_NEAR(w.to_target(0.055), 1.025, 1e-12);
    EXPECT_NEAR(w.to_target(-0.11), 0.95, 1e-12);
    EXPECT_NEAR(w.to_target(0.59), 2.47, 1e-12);
    for (double x = -0.2; x < 0.7; x += 0.013) EXPECT_NEAR(w.to_source(w.to_target(x)), x, 1e-12);
    EXPECT_THROW(TimeWarp({0, 1, 1}, {0, 1, 2}), Error);
}

TEST(TimeWarp, SynthesisPutsSourceBoundariesOnTargetBoundaries) {
    // One take whose marker 0 x coordinate is phone progress (k at the start of phone k):
    // after warping onto different durations the output must read k at target boundary k.
    CorpusTake src;
    src.name = "ramp";
    const std::vector<std::string> labels{"pau", "m", "aa", "p", "pau"};
    const std::vector<double> b{0, 0.2, 0.3, 0.5, 0.6, 0.9};
    for (size_t k = 0; k < labels.size(); ++k) src.phones.push_back({labels[k], b[k], b[k + 1]});
    const double rate = 100;
    src.X = Eigen::MatrixXd::Zero(90, 3);
    for (int n = 0; n < 90; ++n) {
        const double t = n / rate;
        size_t k = 0;
        while (k + 1 < labels.size() && t >= b[k + 1]) ++k;
        src.X(n, 0) = static_cast<double>(k) + (t - b[k]) / (b[k + 1] - b[k]);
    }
    const auto db = UnitDatabase::build(MarkerLayout::from_names({"a"}), rate, {src});
    tts::Utterance u;
    const std::vector<double> tb{0, 0.1, 0.45, 0.55, 0.8, 1.0};
    for (size_t k = 0; k < labels.size(); ++k) u.phones.push_back({labels[k], tb[k], tb[k + 1]});
    SynthOptions opt;
    const auto r = synthesize(db, u, opt);
    ASSERT_EQ(r.units.size(), 1u);
    ASSERT_EQ(r.take.frame_count(), 100);
    for (size_t k = 0; k + 1 < tb.size(); ++k) {
        const int n = static_cast<int>(std::lround(tb[k] * rate));
        EXPECT_NEAR(r.take.frames[static_cast<size_t>(n)].P(0, 0), static_cast<double>(k), 1e-9) << "boundary " << k;
    }
}

TEST(Rbf, ReproducesSamplesAndSmoothFunctions) {
    std::mt19937 rng(5);
    std::uniform_real_distribution<double> jitter(-0.3, 0.3);
    for (int n : {30, 400}) {  // one system, and the windowed path
        Eigen::VectorXd t(n);
        for (int i = 0; i < n; ++i) t[i] = (i + jitter(rng)) / 120.0;  // non-uniform, as after warping
        auto f = [](double x, int c) { return 10.0 * std::sin(2 * std::numbers::pi * (2.0 + c) * x + c) + 3.0 * c * x; };
        Eigen::MatrixXd V(n, 3);
        for (int i = 0; i < n; ++i)
            for (int c = 0; c < 3; ++c) V(i, c) = f(t[i], c);
        const Eigen::MatrixXd at = rbf_resample(t, V, t);
        EXPECT_LT((at - V).cwiseAbs().maxCoeff(), 1e-9) << n;
        const int q = 5 * n;
        Eigen::VectorXd x(q);
        // Between samples, leaving out the two outermost intervals at each end: synthesis
        // queries a fragment only inside its context frames.
        for (int i = 0; i < q; ++i) x[i] = t[2] + (t[n - 3] - t[2]) * i / (q - 1.0);
        const Eigen::MatrixXd y = rbf_resample(t, V, x);
        double worst = 0;
        for (int i = 0; i < q; ++i)
            for (int c = 0; c < 3; ++c) worst = std::max(worst, std::abs(y(i, c) - f(x[i], c)));
        EXPECT_LT(worst, 0.01) << "mm, " << n << " samples";
    }
}

TEST(Blend, WeightsAreContinuousAndMonotone) {
    for (auto k : {BlendKind::Linear, BlendKind::Smoothstep, BlendKind::Cosine, BlendKind::Exponential}) {
        EXPECT_NEAR(blend_weight(k, 0), 0, 1e-12) << blend_name(k);
        EXPECT_NEAR(blend_weight(k, 1), 1, 1e-12) << blend_name(k);
        EXPECT_EQ(blend_weight(k, -0.5), blend_weight(k, 0));
        EXPECT_EQ(blend_weight(k, 1.5), blend_weight(k, 1));
        double prev = 0;
        const double h = 1e-4;
        for (double u = h; u <= 1 + 1e-12; u += h) {
            const double g = blend_weight(k, u);
            EXPECT_GE(g, prev - 1e-15) << blend_name(k);
            EXPECT_LT(g - prev, 6 * h) << blend_name(k) << " jumps at u=" << u;  // Lipschitz: no step
            prev = g;
        }
        EXPECT_EQ(blend_from_name(blend_name(k)), k);
    }
}

TEST(Synthesize, SentenceInCorpusComesBackAsOneUnitWithItsOwnError) {
    // The corpus holds "cleaned" takes (truth + noise); resynthesising a sentence with its own
    // timing must give back that take, so its error against truth is the take's own error.
    SyntheticCorpusOptions o;
    o.sentences = 20;
    o.noise_mm = 0.3;
    auto takes = synthetic_corpus(o);
    const auto db = UnitDatabase::build(synthetic_layout(o.markers), o.rate_hz, takes);
    for (int k : {0, 7, 13}) {
        const auto& t = db.takes()[static_cast<size_t>(k)];
        const Eigen::MatrixXd truth =
            phone_trajectory(t.phones, static_cast<int>(t.X.rows()), o.rate_hz, o.markers, o.pose_scale_mm, o.seed);
        for (auto m : {SelectMethod::Greedy, SelectMethod::Viterbi}) {
            SynthOptions opt;
            opt.select = m;
            opt.frame_count = static_cast<int>(t.X.rows());
            const auto r = synthesize(db, utterance_of(t), opt);
            ASSERT_EQ(r.units.size(), 1u) << select_name(m);
            EXPECT_EQ(r.units[0].kind, "sentence");
            const Eigen::MatrixXd Y = motion_of(r.take);
            EXPECT_NEAR(rms(Y, truth), rms(t.X, truth), 1e-9) << select_name(m);
            EXPECT_GT(rms(t.X, truth), 0.25);
        }
    }
}

TEST(Synthesize, NewSentencesFollowTheKnownTrajectory) {
    SyntheticCorpusOptions o;
    o.sentences = 120;
    const auto db = UnitDatabase::build(synthetic_layout(o.markers), o.rate_hz, synthetic_corpus(o));
    const auto all = grammar_sentences();
    double motion = 0, err_g = 0, err_v = 0;
    int n = 0;
    for (size_t s = 5; s < all.size(); s += 97) {
        const auto t = synthetic_take("new", all[s], o, 5000 + s);
        const auto u = utterance_of(t);
        SynthOptions opt;
        opt.frame_count = static_cast<int>(t.X.rows());
        const auto g = synthesize(db, u, opt);
        opt.select = SelectMethod::Viterbi;
        const auto v = synthesize(db, u, opt);
        err_g += rms(motion_of(g.take), t.X);
        err_v += rms(motion_of(v.take), t.X);
        motion += std::sqrt((t.X.rowwise() - t.X.colwise().mean()).squaredNorm() / static_cast<double>(t.X.size()));
        ++n;
        // Viterbi's objective is no worse than greedy's (greedy's path is one of its candidates).
        auto total = [&](const SynthResult& r) {
            double c = 0;
            for (const auto& x : r.units) c += x.target_cost + x.join_cost + opt.selection.unit_weight;
            return c;
        };
        EXPECT_LE(total(v), total(g) + 1e-9) << all[s];
    }
    // The generated motion is a function of progress through each phone and of the phone's
    // neighbours only, so warped, resampled and blended fragments must reproduce it: what is
    // left is resampling error, far below the motion itself.
    EXPECT_GT(motion / n, 2.0);
    EXPECT_LT(err_g / n, 0.05);
    EXPECT_LT(err_v / n, 0.05);
}

TEST(Synthesize, JoinsAreContinuous) {
    // Two takes, each one constant pose: the output moves from one to the other across the
    // join without a step, for every blend kind.
    std::vector<CorpusTake> takes(2);
    const double rate = 120;
    takes[0] = {"a", "", Eigen::MatrixXd::Constant(60, 3, 0.0), {{"pau", 0, 0.2}, {"m", 0.2, 0.5}}, {}};
    takes[1] = {"b", "", Eigen::MatrixXd::Constant(60, 3, 10.0), {{"m", 0, 0.3}, {"pau", 0.3, 0.5}}, {}};
    const auto db = UnitDatabase::build(MarkerLayout::from_names({"x"}), rate, takes);
    tts::Utterance u;
    u.phones = {{"pau", 0, 0.2}, {"m", 0.2, 0.6}, {"pau", 0.6, 0.8}};
    for (auto k : {BlendKind::Linear, BlendKind::Smoothstep, BlendKind::Cosine, BlendKind::Exponential}) {
        SynthOptions opt;
        opt.blend = k;
        const auto r = synthesize(db, u, opt);
        ASSERT_EQ(r.units.size(), 2u);
        ASSERT_EQ(r.join_times_s.size(), 1u);
        EXPECT_NEAR(r.join_times_s[0], 0.4, 1e-12);
        double worst = 0;
        for (size_t n = 1; n < r.take.frames.size(); ++n)
            worst = std::max(worst, std::abs(r.take.frames[n].P(0, 0) - r.take.frames[n - 1].P(0, 0)));
        EXPECT_NEAR(r.take.frames.front().P(0, 0), 0, 1e-9);
        EXPECT_NEAR(r.take.frames.back().P(0, 0), 10, 1e-9);
        // 0.2 s overlap = 24 frames; the steepest g (exponential, λ = 5) moves ≤ 5/(1−e⁻⁵)/24 per frame.
        EXPECT_LT(worst, 10 * 5.1 / 24) << blend_name(k);
    }
}

TEST(Synthesize, AudioAndMotionHaveEqualDuration) {
    SyntheticCorpusOptions o;
    o.sentences = 120;
    const auto db = UnitDatabase::build(synthetic_layout(o.markers), o.rate_hz, synthetic_corpus(o));
    const auto t = synthetic_take("x", "the time is now almost ten past six pm", o, 99);
    for (double rate : {120.0, 60.0, 29.97}) {
        auto u = utterance_of(t);
        u.audio.sample_rate = 16000;
        u.audio.samples.assign(static_cast<size_t>(std::lround(t.phones.back().end_s * 16000)) + 123, 0.0f);
        SynthOptions opt;
        opt.rate_hz = rate;
        const auto r = synthesize(db, u, opt);
        EXPECT_LE(std::abs(r.take.duration_s() - u.audio.duration_s()), 1.0 / rate) << rate;
        ASSERT_TRUE(r.take.audio);
        EXPECT_EQ(r.take.audio->samples.size(), u.audio.samples.size());
    }
}

TEST(Synthesize, MissingDiphoneIsNamedOrFallsBack) {
    const double rate = 100;
    auto take = [rate](std::string name, std::vector<PhoneSegment> ph) {
        CorpusTake t;
        t.name = std::move(name);
        t.phones = std::move(ph);
        const int frames = static_cast<int>(std::lround(t.phones.back().end_s * rate));
        t.X.resize(frames, 3);
        for (int n = 0; n < frames; ++n) t.X.row(n) << std::sin(n * 0.1), std::cos(n * 0.07), 0.01 * n;
        return t;
    };
    const auto db = UnitDatabase::build(
        MarkerLayout::from_names({"x"}), rate,
        {take("time", {{"pau", 0, 0.2}, {"t", 0.2, 0.3}, {"ay", 0.3, 0.45}, {"m", 0.45, 0.55}, {"pau", 0.55, 0.8}}),
         take("three", {{"pau", 0, 0.2}, {"th", 0.2, 0.3}, {"r", 0.3, 0.4}, {"iy", 0.4, 0.55}, {"pau", 0.55, 0.8}})});
    tts::Utterance u;
    u.phones = {{"pau", 0, 0.2}, {"t", 0.2, 0.3}, {"ay", 0.3, 0.4}, {"m", 0.4, 0.5}, {"th", 0.5, 0.6},
                {"r", 0.6, 0.7}, {"iy", 0.7, 0.8}, {"pau", 0.8, 1.0}};
    u.words = {{"time", 0.2, 0.5}, {"three", 0.5, 0.8}};
    SynthOptions strict;
    strict.selection.missing = MissingDiphone::Error;
    try {
        synthesize(db, u, strict);
        FAIL() << "expected an error";
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("diphone 'm-th'"), std::string::npos) << e.what();
        EXPECT_NE(std::string(e.what()).find("time three"), std::string::npos) << e.what();
        EXPECT_NE(std::string(e.what()).find("--missing error"), std::string::npos) << e.what();
    }
    // By default the missing diphone becomes single-phone units joined at the boundary, reported.
    SynthOptions opt;
    EXPECT_EQ(opt.selection.missing, MissingDiphone::PhoneFallback);
    for (auto m : {SelectMethod::Greedy, SelectMethod::Viterbi}) {
        opt.select = m;
        const auto r = synthesize(db, u, opt);
        ASSERT_EQ(r.units.size(), 2u);
        EXPECT_EQ(r.units[0].take, "time");
        EXPECT_EQ(r.units[1].take, "three");
        EXPECT_NEAR(r.join_times_s[0], 0.5, 1e-12);  // at the phone boundary, not mid-phone
        EXPECT_EQ(r.take.frame_count(), 100);
        for (const auto& f : r.take.frames) EXPECT_TRUE(f.P.allFinite());
        ASSERT_EQ(r.stand_ins.size(), 1u);
        EXPECT_EQ(r.stand_ins[0].kind, "diphone");
        EXPECT_EQ(r.stand_ins[0].missing, "m-th");
        EXPECT_EQ(r.stand_ins[0].word, "time three");
        EXPECT_EQ(r.stand_ins[0].target_phone, 3);
    }
    // A phone the corpus never saw: with --missing error it is named; by default a phone of
    // the nearest viseme class that the corpus has stands in ('zh' is post-alveolar; the
    // corpus has none, so the alveolar 't' of the next class).
    u.phones[3].label = "zh";
    try {
        synthesize(db, u, strict);
        FAIL() << "expected an error";
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("'zh'"), std::string::npos) << e.what();
    }
    const auto r = synthesize(db, u, opt);
    ASSERT_FALSE(r.stand_ins.empty());
    EXPECT_EQ(r.stand_ins[0].kind, "phone");
    EXPECT_EQ(r.stand_ins[0].missing, "zh");
    EXPECT_EQ(r.stand_ins[0].used, "t");
    EXPECT_EQ(r.stand_ins[0].word, "time");
    EXPECT_NE(r.stand_ins[0].message().find("'t' stands in"), std::string::npos);
    for (const auto& f : r.take.frames) EXPECT_TRUE(f.P.allFinite());
}
