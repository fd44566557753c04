// TextGrid, HTK / xwaves labels, TRC and WAV: readers, writers, round trips and bad input.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <fstream>
#include <random>
#include <sstream>

#include "core/error.h"
#include "replay/htk_lab.h"
#include "replay/textgrid.h"
#include "replay/trc.h"
#include "replay/wav.h"
#include "tests/support/test_support.h"

using namespace mofrag;
using namespace mofrag::replay;
namespace fs = std::filesystem;

namespace {

using mofrag::test::read_file;
using mofrag::test::write_file;


// prefix + number (appending, which avoids a GCC 12 -Wrestrict false positive on "x" + string).
std::string numbered(const char* prefix, int i) {
    std::string s(prefix);
    s += std::to_string(i);
    return s;
}

template <typename F>
std::string error_of(F&& f) {
    try {
        f();
    } catch (const Error& e) {
        return e.what();
    }
    return "(no error)";
}

std::string replace_all(std::string s, const std::string& from, const std::string& to) {
    for (size_t p = 0; (p = s.find(from, p)) != std::string::npos; p += to.size()) s.replace(p, from.size(), to);
    return s;
}

// A TextGrid exactly as Praat's "Save as text file" writes it (long form).
const std::string kLong =
    "File type = \"ooTextFile\"\n"
    "Object class = \"TextGrid\"\n"
    "\n"
    "xmin = 0 \n"
    "xmax = 1.25 \n"
    "tiers? <exists> \n"
    "size = 2 \n"
    "item []: \n"
    "    item [1]:\n"
    "        class = \"IntervalTier\" \n"
    "        name = \"phones\" \n"
    "        xmin = 0 \n"
    "        xmax = 1.25 \n"
    "        intervals: size = 3 \n"
    "        intervals [1]:\n"
    "            xmin = 0 \n"
    "            xmax = 0.2 \n"
    "            text = \"\" \n"
    "        intervals [2]:\n"
    "            xmin = 0.2 \n"
    "            xmax = 0.75 \n"
    "            text = \"say \"\"hi\"\"\" \n"
    "        intervals [3]:\n"
    "            xmin = 0.75 \n"
    "            xmax = 1.25 \n"
    "            text = \"w\" \n"
    "    item [2]:\n"
    "        class = \"IntervalTier\" \n"
    "        name = \"words\" \n"
    "        xmin = 0 \n"
    "        xmax = 1.25 \n"
    "        intervals: size = 1 \n"
    "        intervals [1]:\n"
    "            xmin = 0 \n"
    "            xmax = 1.25 \n"
    "            text = \"one\" \n";

// The same grid in Praat's short text form ("Save as short text file").
const std::string kShort =
    "File type = \"ooTextFile\"\n"
    "Object class = \"TextGrid\"\n"
    "\n"
    "0\n1.25\n<exists>\n2\n"
    "\"IntervalTier\"\n\"phones\"\n0\n1.25\n3\n"
    "0\n0.2\n\"\"\n"
    "0.2\n0.75\n\"say \"\"hi\"\"\"\n"
    "0.75\n1.25\n\"w\"\n"
    "\"IntervalTier\"\n\"words\"\n0\n1.25\n1\n"
    "0\n1.25\n\"one\"\n";

void expect_known_grid(const TextGrid& g) {
    EXPECT_EQ(g.xmin, 0);
    EXPECT_EQ(g.xmax, 1.25);
    ASSERT_EQ(g.tiers.size(), 2u);
    EXPECT_EQ(g.tiers[0].name, "phones");
    ASSERT_EQ(g.tiers[0].intervals.size(), 3u);
    EXPECT_EQ(g.tiers[0].intervals[0], (Segment{"", 0, 0.2}));
    EXPECT_EQ(g.tiers[0].intervals[1], (Segment{"say \"hi\"", 0.2, 0.75}));
    EXPECT_EQ(g.tiers[0].intervals[2], (Segment{"w", 0.75, 1.25}));
    ASSERT_NE(g.tier("WORDS"), nullptr);
    EXPECT_EQ(g.tier("words")->intervals, (std::vector<Segment>{{"one", 0, 1.25}}));
    EXPECT_EQ(g.tier("nope"), nullptr);
}

std::string utf16(const std::string& ascii_with_schwa, bool little) {
    // Encodes ASCII text where the two bytes "@@" stand for U+0259 (ə), plus a BOM.
    std::string out = little ? std::string("\xFF\xFE", 2) : std::string("\xFE\xFF", 2);
    auto unit = [&](std::uint16_t u) {
        if (little) out += static_cast<char>(u & 0xFF), out += static_cast<char>(u >> 8);
        else out += static_cast<char>(u >> 8), out += static_cast<char>(u & 0xFF);
    };
    for (size_t i = 0; i < ascii_with_schwa.size(); ++i) {
        if (ascii_with_schwa.compare(i, 2, "@@") == 0) {
            unit(0x0259);
            ++i;
        } else {
            unit(static_cast<unsigned char>(ascii_with_schwa[i]));
        }
    }
    return out;
}

}  // namespace

// ----------------------------------------------------------------------------------- TextGrid

TEST(FormatsTextGrid, LongAndShortFormsReadTheSame) {
    expect_known_grid(parse_textgrid(kLong, "long.TextGrid"));
    expect_known_grid(parse_textgrid(kShort, "short.TextGrid"));
    expect_known_grid(parse_textgrid(replace_all(kLong, "\n", "\r\n"), "crlf.TextGrid"));
    expect_known_grid(parse_textgrid("\xEF\xBB\xBF" + kShort, "bom.TextGrid"));
}

TEST(FormatsTextGrid, Utf16WithByteOrderMark) {
    const std::string text = replace_all(kLong, "\"w\"", "\"@@\"");
    for (bool little : {true, false}) {
        const TextGrid g = parse_textgrid(utf16(text, little), "utf16.TextGrid");
        ASSERT_EQ(g.tiers.size(), 2u);
        EXPECT_EQ(g.tiers[0].intervals[2].label, "\xC9\x99") << little;  // U+0259 in UTF-8
    }
}

TEST(FormatsTextGrid, PointTiersAreSkippedWithAWarning) {
    const std::string text =
        "File type = \"ooTextFile\"\nObject class = \"TextGrid\"\n\n0\n2\n<exists>\n2\n"
        "\"TextTier\"\n\"events\"\n0\n2\n2\n0.5\n\"click\"\n1.5\n\"pop\"\n"
        "\"IntervalTier\"\n\"words\"\n0\n2\n1\n0\n2\n\"hello\"\n";
    const TextGrid g = parse_textgrid(text, "points.TextGrid");
    ASSERT_EQ(g.tiers.size(), 1u);
    EXPECT_EQ(g.tiers[0].name, "words");
    ASSERT_EQ(g.warnings.size(), 1u);
    EXPECT_NE(g.warnings[0].find("events"), std::string::npos);
}

TEST(FormatsTextGrid, WriterProducesPraatsLongForm) {
    TextGrid g;
    g.xmin = 0;
    g.xmax = 1.25;
    g.tiers.push_back({"phones", {{"", 0, 0.2}, {"say \"hi\"", 0.2, 0.75}, {"w", 0.75, 1.25}}});
    g.tiers.push_back({"words", {{"one", 0, 1.25}}});
    const fs::path p = test::temp_dir("tg") / "out.TextGrid";
    write_textgrid(p, g);
    EXPECT_EQ(read_file(p), kLong);
    expect_known_grid(read_textgrid(p));
}

TEST(FormatsTextGrid, RoundTripOfGeneratedGrid) {
    std::mt19937 rng(3);
    std::uniform_real_distribution<double> step(0.001, 0.3);
    TextGrid g;
    g.xmin = 0;
    for (const char* name : {"phones", "words", "syllables"}) {
        TextGridTier t{name, {}};
        double x = 0;
        for (int i = 0; i < 200; ++i) {
            const double e = x + step(rng);
            t.intervals.push_back({i % 7 == 0 ? "" : numbered("p", i) + (i % 5 == 0 ? " \"q\"" : ""), x, e});
            x = e;
        }
        g.xmax = std::max(g.xmax, x);
        g.tiers.push_back(t);
    }
    for (auto& t : g.tiers) t.intervals.back().end_s = g.xmax;
    const fs::path p = test::temp_dir("tg") / "gen.TextGrid";
    write_textgrid(p, g);
    const TextGrid back = read_textgrid(p);
    ASSERT_EQ(back.tiers.size(), g.tiers.size());
    EXPECT_EQ(back.xmax, g.xmax);
    for (size_t k = 0; k < g.tiers.size(); ++k) {
        EXPECT_EQ(back.tiers[k].name, g.tiers[k].name);
        EXPECT_EQ(back.tiers[k].intervals, g.tiers[k].intervals);  // exact: shortest round-trip numbers
    }
}

TEST(FormatsTextGrid, FromSegmentsFillsGaps) {
    const std::vector<Segment> phones{{"pau", 0, 0.1}, {"w", 0.1, 0.2}, {"ah", 0.2, 0.35}, {"n", 0.35, 0.5}, {"pau", 0.5, 0.7}};
    const std::vector<Segment> words{{"one", 0.1, 0.5}};
    const TextGrid g = textgrid_from_segments(phones, words, 0.8);
    EXPECT_EQ(g.xmax, 0.8);
    ASSERT_NE(g.tier("phones"), nullptr);
    const auto& p = g.tier("phones")->intervals;
    ASSERT_EQ(p.size(), 6u);
    EXPECT_EQ(p.back(), (Segment{"", 0.7, 0.8}));
    const auto& w = g.tier("words")->intervals;
    EXPECT_EQ(w, (std::vector<Segment>{{"", 0, 0.1}, {"one", 0.1, 0.5}, {"", 0.5, 0.8}}));
    EXPECT_EQ(labelled_segments(*g.tier("words")), words);
    EXPECT_EQ(labelled_segments(*g.tier("phones")), phones);
    // Intervals tile the grid without gaps.
    for (const auto& t : g.tiers)
        for (size_t i = 1; i < t.intervals.size(); ++i) EXPECT_EQ(t.intervals[i].start_s, t.intervals[i - 1].end_s);
}

TEST(FormatsTextGrid, TruncatedAndGarbageInputGiveFormatErrors) {
    // Every strict prefix of a valid file is invalid (except where it still parses fully).
    for (size_t n = 0; n < kShort.size(); n += 7) {
        const std::string cut = kShort.substr(0, n);
        try {
            parse_textgrid(cut, "cut.TextGrid");
        } catch (const FormatError& e) {
            EXPECT_NE(std::string(e.what()).find("cut.TextGrid"), std::string::npos) << e.what();
            continue;
        }
        ADD_FAILURE() << "prefix of " << n << " bytes was accepted";
    }
    std::mt19937 rng(11);
    for (int k = 0; k < 50; ++k) {
        std::string junk(static_cast<size_t>(rng() % 300), '\0');
        for (auto& c : junk) c = static_cast<char>(rng() & 0xFF);
        EXPECT_THROW(parse_textgrid(junk, "junk.TextGrid"), FormatError);
    }
    // A count larger than the file can hold is refused before anything is allocated.
    const std::string huge = replace_all(kShort, "\n3\n", "\n999999999999\n");
    const std::string what = error_of([&] { parse_textgrid(huge, "huge.TextGrid"); });
    EXPECT_NE(what.find("number of intervals"), std::string::npos) << what;
    EXPECT_THROW(parse_textgrid(replace_all(kShort, "0.75\n1.25", "0.75\n0.5"), "order.TextGrid"), FormatError);
    EXPECT_THROW(parse_textgrid("File type = \"ooBinaryFile\"\n", "bin.TextGrid"), FormatError);
    EXPECT_THROW(read_textgrid(test::temp_dir("tg") / "missing.TextGrid"), IoError);
}

// ------------------------------------------------------------------------------ HTK / xwaves

TEST(FormatsLab, HtkLabels) {
    const fs::path p = test::temp_dir("lab") / "a.lab";
    // HTK units are 100 ns; extra columns (scores) are allowed; "///" starts an alternative.
    write_file(p, "0 2000000 sil\r\n2000000 3500000 w -12.5\n3500000 5000000 ah\n5000000 6000000 n\n///\n0 6000000 one\n");
    const auto s = read_lab(p);
    ASSERT_EQ(s.size(), 4u);
    EXPECT_EQ(s[0].label, "sil");
    EXPECT_DOUBLE_EQ(s[0].end_s, 0.2);
    EXPECT_EQ(s[1].label, "w");
    EXPECT_DOUBLE_EQ(s[1].start_s, 0.2);
    EXPECT_DOUBLE_EQ(s[1].end_s, 0.35);
    EXPECT_DOUBLE_EQ(s[3].end_s, 0.6);
}

TEST(FormatsLab, FestivalXwavesLabels) {
    const fs::path p = test::temp_dir("lab") / "f.lab";
    write_file(p, "separator ;\nnfields 1\n#\n    0.110000  125 pau\n    0.250000  125 w\n    0.3125 125 ah ;\n 0.5 125 n\n");
    const auto s = read_lab(p);
    ASSERT_EQ(s.size(), 4u);
    EXPECT_EQ(s[0], (Segment{"pau", 0, 0.11}));
    EXPECT_EQ(s[1], (Segment{"w", 0.11, 0.25}));
    EXPECT_EQ(s[2], (Segment{"ah", 0.25, 0.3125}));
    EXPECT_EQ(s[3], (Segment{"n", 0.3125, 0.5}));
}

TEST(FormatsLab, HtkRoundTrip) {
    std::vector<Segment> segs;
    double t = 0;
    for (int i = 0; i < 50; ++i) {
        const double e = t + 0.0123 * (1 + i % 4);
        segs.push_back({numbered("p", i), t, e});
        t = e;
    }
    const fs::path p = test::temp_dir("lab") / "rt.lab";
    write_htk_lab(p, segs);
    const auto back = read_lab(p);
    ASSERT_EQ(back.size(), segs.size());
    for (size_t i = 0; i < segs.size(); ++i) {
        EXPECT_EQ(back[i].label, segs[i].label);
        EXPECT_NEAR(back[i].start_s, segs[i].start_s, 1e-7);  // 100 ns resolution
        EXPECT_NEAR(back[i].end_s, segs[i].end_s, 1e-7);
    }
    EXPECT_THROW(write_htk_lab(p, {{"two words", 0, 1}}), Error);
}

TEST(FormatsLab, BadLabelFiles) {
    const fs::path dir = test::temp_dir("lab");
    write_file(dir / "float.lab", "0.0 0.5 a\n");
    std::string what = error_of([&] { read_lab(dir / "float.lab"); });
    EXPECT_NE(what.find("float.lab"), std::string::npos) << what;
    EXPECT_NE(what.find("line 1"), std::string::npos) << what;
    write_file(dir / "back.lab", "#\n0.5 125 a\n0.2 125 b\n");
    EXPECT_THROW(read_lab(dir / "back.lab"), FormatError);
    write_file(dir / "rev.lab", "500 100 a\n");
    EXPECT_THROW(read_lab(dir / "rev.lab"), FormatError);
    write_file(dir / "words.lab", "hello world\n");
    EXPECT_THROW(read_lab(dir / "words.lab"), FormatError);
    EXPECT_THROW(read_lab(dir / "missing.lab"), IoError);
}

// ---------------------------------------------------------------------------------------- TRC

namespace {

Take generated_take(int markers, int frames) {
    Take t;
    for (int k = 0; k < markers; ++k) t.layout.add({numbered("M", k), MarkerGroup::Other, std::nullopt});
    t.rate_hz = 120;
    t.first_frame = 7;
    t.units = "mm";
    for (int f = 0; f < frames; ++f) {
        MarkerFrame fr(markers);
        fr.index = t.first_frame + f;
        fr.source_time_s = f / t.rate_hz;
        for (int k = 0; k < markers; ++k)
            if ((f + k) % 9 != 0)  // a regular pattern of gaps
                fr.set(k, Eigen::Vector3d(100 * k + std::sin(0.1 * f), -50.0 + 1.0 / 3 * f, 1e-3 * k * f));
        t.frames.push_back(fr);
    }
    return t;
}

}  // namespace

TEST(FormatsTrc, ReadsAHandWrittenFile) {
    const fs::path p = test::temp_dir("trc") / "hand.trc";
    write_file(p,
               "PathFileType\t4\t(X/Y/Z)\thand.trc\r\n"
               "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames\r\n"
               "60.00\t60.00\t3\t2\tm\t60.00\t10\t3\r\n"
               "Frame#\tTime\tNose\t\t\tChin\t\t\r\n"
               "\t\tX1\tY1\tZ1\tX2\tY2\tZ2\r\n"
               "\r\n"
               "10\t0.000\t1.5\t2.5\t3.5\t-1\t-2\t-3\r\n"
               "11\t0.01667\t\t\t\t4\t5\t6\r\n"
               "12\t0.03333\t7\t8\t9\r\n");
    const Take t = read_trc(p);
    EXPECT_EQ(t.rate_hz, 60);
    EXPECT_EQ(t.units, "m");
    EXPECT_EQ(t.layout.names(), (std::vector<std::string>{"Nose", "Chin"}));
    EXPECT_EQ(t.first_frame, 10);
    ASSERT_EQ(t.frame_count(), 3);
    EXPECT_TRUE(t.frames[0].valid(0));
    EXPECT_EQ(t.frames[0].P.row(0), Eigen::RowVector3d(1.5, 2.5, 3.5));
    EXPECT_EQ(t.frames[0].P.row(1), Eigen::RowVector3d(-1, -2, -3));
    EXPECT_FALSE(t.frames[1].valid(0));  // empty cells
    EXPECT_TRUE(t.frames[1].valid(1));
    EXPECT_FALSE(t.frames[2].valid(1));  // row ends early
    EXPECT_EQ(t.frames[2].index, 12);
    EXPECT_NEAR(t.frames[1].source_time_s, 0.01667, 1e-12);
}

TEST(FormatsTrc, RoundTripKeepsGapsExactly) {
    const Take a = generated_take(5, 40);
    const fs::path p = test::temp_dir("trc") / "gen.trc";
    write_trc(p, a);
    const Take b = read_trc(p);
    EXPECT_EQ(b.rate_hz, a.rate_hz);
    EXPECT_EQ(b.units, a.units);
    EXPECT_EQ(b.first_frame, a.first_frame);
    EXPECT_EQ(b.layout.names(), a.layout.names());
    ASSERT_EQ(b.frame_count(), a.frame_count());
    for (int f = 0; f < a.frame_count(); ++f) {
        EXPECT_EQ(b.frames[static_cast<size_t>(f)].index, a.first_frame + f);
        EXPECT_NEAR(b.frames[static_cast<size_t>(f)].source_time_s, f / 120.0, 1e-12);
        for (int k = 0; k < 5; ++k) {
            ASSERT_EQ(b.frames[static_cast<size_t>(f)].valid(k), a.frames[static_cast<size_t>(f)].valid(k)) << f << " " << k;
            if (a.frames[static_cast<size_t>(f)].valid(k)) {
                EXPECT_EQ(b.frames[static_cast<size_t>(f)].P.row(k), a.frames[static_cast<size_t>(f)].P.row(k));
            }
        }
    }
    // The file is tab separated with the documented header lines.
    const std::string text = read_file(p);
    EXPECT_EQ(text.rfind("PathFileType\t4\t(X/Y/Z)\tgen.trc\n", 0), 0u);
    EXPECT_NE(text.find("DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames\n"
                        "120\t120\t40\t5\tmm\t120\t7\t40\n"),
              std::string::npos);
    EXPECT_NE(text.find("Frame#\tTime\tM0\t\t\tM1\t\t\t"), std::string::npos);
    EXPECT_NE(text.find("\t\tX1\tY1\tZ1\tX2\tY2\tZ2"), std::string::npos);
}

TEST(FormatsTrc, TruncatedAndBadFiles) {
    const fs::path dir = test::temp_dir("trc");
    write_trc(dir / "full.trc", generated_take(3, 10));
    const std::string full = read_file(dir / "full.trc");
    // Cut in the last data rows: fewer rows than NumFrames.
    write_file(dir / "cut.trc", full.substr(0, full.size() - 120));
    std::string what = error_of([&] { read_trc(dir / "cut.trc"); });
    EXPECT_NE(what.find("cut.trc"), std::string::npos) << what;
    EXPECT_NE(what.find("NumFrames"), std::string::npos) << what;
    // Cut inside the header.
    write_file(dir / "head.trc", full.substr(0, 60));
    EXPECT_THROW(read_trc(dir / "head.trc"), FormatError);
    write_file(dir / "empty.trc", "");
    EXPECT_THROW(read_trc(dir / "empty.trc"), FormatError);
    write_file(dir / "text.trc", replace_all(full, "\t0.1", "\tabc"));
    what = error_of([&] { read_trc(dir / "text.trc"); });
    EXPECT_NE(what.find("not a number"), std::string::npos) << what;
    // A huge NumMarkers with a short names row is refused.
    write_file(dir / "markers.trc", replace_all(full, "\t10\t3\tmm", "\t10\t300000000\tmm"));
    EXPECT_THROW(read_trc(dir / "markers.trc"), FormatError);
    std::mt19937 rng(5);
    std::string junk(2000, '\0');
    for (auto& c : junk) c = static_cast<char>(rng() & 0xFF);
    write_file(dir / "junk.trc", junk);
    EXPECT_THROW(read_trc(dir / "junk.trc"), FormatError);
    EXPECT_THROW(read_trc(dir / "missing.trc"), IoError);
}

// ---------------------------------------------------------------------------------------- WAV

TEST(FormatsWav, RoundTripIs16BitPcm) {
    Audio a;
    a.sample_rate = 16000;
    a.channels = 2;
    const int n = 4000;
    for (int i = 0; i < n; ++i) {
        a.samples.push_back(static_cast<float>(0.5 * std::sin(2 * M_PI * 440 * i / 16000.0)));
        a.samples.push_back(static_cast<float>(-0.25 * std::cos(2 * M_PI * 100 * i / 16000.0)));
    }
    const fs::path p = test::temp_dir("wav") / "tone.wav";
    write_wav(p, a);
    // RIFF/WAVE with a 16-bit PCM fmt chunk: format 1, 2 channels, 16000 Hz, 16 bits.
    const std::string bytes = read_file(p);
    ASSERT_GE(bytes.size(), 44u);
    EXPECT_EQ(bytes.substr(0, 4), "RIFF");
    EXPECT_EQ(bytes.substr(8, 4), "WAVE");
    std::uint16_t fmt, ch, bits;
    std::uint32_t rate;
    std::memcpy(&fmt, bytes.data() + 20, 2);
    std::memcpy(&ch, bytes.data() + 22, 2);
    std::memcpy(&rate, bytes.data() + 24, 4);
    std::memcpy(&bits, bytes.data() + 34, 2);
    EXPECT_EQ(fmt, 1);
    EXPECT_EQ(ch, 2);
    EXPECT_EQ(rate, 16000u);
    EXPECT_EQ(bits, 16);

    const Audio b = read_wav(p);
    EXPECT_EQ(b.sample_rate, 16000);
    EXPECT_EQ(b.channels, 2);
    ASSERT_EQ(b.samples.size(), a.samples.size());
    for (size_t i = 0; i < a.samples.size(); ++i) ASSERT_NEAR(b.samples[i], a.samples[i], 1.0 / 32768 + 1e-6) << i;
    EXPECT_NEAR(b.duration_s(), 0.25, 1e-9);
}

TEST(FormatsWav, ClipsOutOfRangeSamples) {
    Audio a;
    a.samples = {2.0f, -3.0f, 0.5f, std::nanf("")};
    const fs::path p = test::temp_dir("wav") / "clip.wav";
    write_wav(p, a);
    const Audio b = read_wav(p);
    ASSERT_EQ(b.samples.size(), 4u);
    EXPECT_GT(b.samples[0], 0.999f);
    EXPECT_LE(b.samples[1], -0.999f);
    EXPECT_NEAR(b.samples[2], 0.5f, 1e-4);
    EXPECT_EQ(b.samples[3], 0.0f);
}

TEST(FormatsWav, BadFiles) {
    const fs::path dir = test::temp_dir("wav");
    write_file(dir / "junk.wav", std::string(1000, 'x'));
    const std::string what = error_of([&] { read_wav(dir / "junk.wav"); });
    EXPECT_NE(what.find("junk.wav"), std::string::npos) << what;
    write_file(dir / "empty.wav", "");
    EXPECT_THROW(read_wav(dir / "empty.wav"), FormatError);
    EXPECT_THROW(read_wav(dir / "missing.wav"), IoError);
    Audio bad;
    bad.channels = 2;
    bad.samples = {0.1f, 0.2f, 0.3f};
    EXPECT_THROW(write_wav(dir / "bad.wav", bad), Error);
}

TEST(FormatsTextGrid, FolderIsNotAFile) {
    const auto dir = mofrag::test::temp_dir("textgrid_folder");
    fs::create_directories(dir / "take.TextGrid");
    try {
        (void)read_textgrid(dir / "take.TextGrid");
        ADD_FAILURE() << "a folder read as a TextGrid";
    } catch (const IoError& e) {
        EXPECT_NE(std::string(e.what()).find("is a folder, expected a file"), std::string::npos) << e.what();
    }
}
