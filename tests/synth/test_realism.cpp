#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>
#include <cstring>
#include <tuple>

#include <nlohmann/json.hpp>

#include "core/error.h"
#include "replay/c3d.h"
#include "replay/textgrid.h"
#include "replay/trc.h"
#include "replay/wav.h"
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
    EXPECT_EQ(c.frames_unseen, 1);   // and is counted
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

namespace {

// A MATLAB v5 file written from its specification: 128-byte header, then miMATRIX elements.
struct MatWriter {
    static std::string element(std::uint32_t type, const std::string& bytes) {
        std::string s(8, '\0');
        const std::uint32_t n = static_cast<std::uint32_t>(bytes.size());
        std::memcpy(s.data(), &type, 4);
        std::memcpy(s.data() + 4, &n, 4);
        s += bytes;
        s.append((8 - s.size() % 8) % 8, '\0');
        return s;
    }
    template <class T>
    static std::string raw(const std::vector<T>& v) {
        return std::string(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(T));
    }
    static std::string matrix(std::uint32_t cls, std::vector<std::int32_t> dims, const std::string& content,
                              const std::string& name = "") {
        return element(14, element(6, raw(std::vector<std::uint32_t>{cls, 0})) + element(5, raw(dims)) +
                               element(1, name) + content);
    }
    static std::string doubles(std::vector<std::int32_t> dims, const std::vector<double>& v) {  // column-major
        return matrix(6, dims, element(9, raw(v)));
    }
    static std::string text(const std::string& s) {
        std::vector<std::uint16_t> u(s.begin(), s.end());
        return matrix(4, {1, static_cast<std::int32_t>(s.size())}, element(17, raw(u)));
    }
    // A 1 × #items struct array; items[k] holds one value per field, in field order.
    static std::string structs(const std::vector<std::string>& fields, const std::vector<std::vector<std::string>>& items,
                               const std::string& name = "") {
        std::string names;
        for (const auto& f : fields) names += f + std::string(32 - f.size(), '\0');
        std::string content = element(5, raw(std::vector<std::int32_t>{32})) + element(1, names);
        for (const auto& item : items)
            for (const auto& v : item) content += v;
        return matrix(2, {1, static_cast<std::int32_t>(items.size())}, content, name);
    }
    static std::string file(const std::string& body) {
        std::string h = "MATLAB 5.0 MAT-file, written by the mofrag tests";
        h.resize(116, ' ');
        h.append(8, '\0');
        h += std::string("\x00\x01", 2);
        h += "IM";
        return h + body;
    }
};

}  // namespace

TEST(EmaConvert, MatV5TakeBecomesTrcTextGridAndWav) {
    // A take in the MVIEW layout (AUDIO with WORDS and PHONES, then UL and LL sensors with six
    // columns), from known numbers: the converter's files must carry them back.
    using W = MatWriter;
    const std::vector<std::string> fields{"NAME", "SRATE", "SIGNAL", "SENTENCE", "WORDS", "PHONES"};
    auto labels = [](const std::vector<std::tuple<std::string, double, double>>& v) {
        std::vector<std::vector<std::string>> items;
        for (const auto& [l, a, b] : v) items.push_back({W::text(l), W::doubles({1, 2}, {a, b})});
        return W::structs({"LABEL", "OFFS"}, items);
    };
    std::vector<double> audio(1600);
    for (size_t i = 0; i < audio.size(); ++i) audio[i] = 0.5 * std::sin(2 * std::numbers::pi * 440 * i / 16000.0);
    auto sensor = [](double z0) {  // 10 samples × 6: x, y, z, then two angles and a residual
        std::vector<double> v(60);
        for (int r = 0; r < 10; ++r) {
            v[r] = 1.5 + r;             // x
            v[10 + r] = -2.0;           // y
            v[20 + r] = z0 - 0.5 * r;   // z
            v[30 + r] = v[40 + r] = v[50 + r] = 99;
        }
        return v;
    };
    const std::string empty = W::doubles({0, 0}, {});
    const std::string mat = W::file(W::structs(
        fields,
        {{W::text("AUDIO"), W::doubles({1, 1}, {16000}), W::doubles({1600, 1}, audio), W::text("The cat."),
          labels({{"sp", 0, 0.02}, {"THE", 0.02, 0.05}, {"CAT", 0.05, 0.1}}),
          labels({{"sp", 0, 0.02}, {"DH", 0.02, 0.035}, {"AH0", 0.035, 0.05}, {"K", 0.05, 0.07}, {"AE1", 0.07, 0.09}, {"T", 0.09, 0.1}})},
         {W::text("UL"), W::doubles({1, 1}, {100}), W::doubles({10, 6}, sensor(5)), empty, empty, empty},
         {W::text("LL"), W::doubles({1, 1}, {100}), W::doubles({10, 6}, sensor(-20)), empty, empty, empty}},
        "data"));
    const auto dir = test::temp_dir("ema");
    test::write_file(dir / "take.mat", mat);
    const std::string script = (test::source_dir() / "scripts" / "ema_convert").string();
    auto r = test::run_command("python3 " + script + " " + (dir / "take.mat").string() + " " + (dir / "out").string() +
                               " --stem t");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const auto j = nlohmann::json::parse(r.out);
    EXPECT_EQ(j["sentence"], "The cat.");
    EXPECT_EQ(j["words"], 2);
    EXPECT_EQ(j["phones"], 5);

    const Take t = replay::read_trc(dir / "out" / "t.trc");
    ASSERT_EQ(t.layout.names(), (std::vector<std::string>{"UL", "LL"}));
    EXPECT_DOUBLE_EQ(t.rate_hz, 100);
    ASSERT_EQ(t.frame_count(), 10);
    EXPECT_NEAR(t.frames[3].P(0, 0), 4.5, 1e-4);
    EXPECT_NEAR(t.frames[3].P(1, 2), -21.5, 1e-4);
    EXPECT_NEAR(lip_aperture(t, "UL", "LL").value_mm[7], 25.0, 1e-3);

    const auto g = replay::read_textgrid(dir / "out" / "t.TextGrid");
    ASSERT_TRUE(g.tier("words"));
    const auto words = replay::labelled_segments(*g.tier("words"));
    ASSERT_EQ(words.size(), 2u);  // the silence is not a word
    EXPECT_EQ(words[1].label, "CAT");
    EXPECT_NEAR(words[1].start_s, 0.05, 1e-6);
    EXPECT_EQ(replay::labelled_segments(*g.tier("phones")).size(), 5u);

    const Audio a = replay::read_wav(dir / "out" / "t.wav");
    EXPECT_EQ(a.sample_rate, 16000);
    ASSERT_EQ(a.samples.size(), 1600u);
    EXPECT_NEAR(a.samples[10], audio[10], 1e-3);

    // A file cut short: one line naming it, exit 1.
    test::write_file(dir / "cut.mat", mat.substr(0, 300));
    r = test::run_command("python3 " + script + " " + (dir / "cut.mat").string() + " " + (dir / "out2").string());
    EXPECT_EQ(r.exit_code, 1);
    EXPECT_NE(r.err.find("cut.mat"), std::string::npos) << r.err;
}
