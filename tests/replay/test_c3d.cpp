// C3D reader / writer tests. Expected values come from the sample suite's README, from
// other encodings of the same data, from raw byte decoding done here, or from generated takes.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstring>
#include <fstream>
#include <random>
#include <sstream>

#include "core/error.h"
#include "replay/c3d.h"
#include "tests/support/test_support.h"

using namespace mofrag;
using namespace mofrag::replay;

namespace {

std::string slurp(const std::filesystem::path& p) { return mofrag::test::read_file(p); }


std::uint16_t le16(const std::string& b, std::size_t at) {
    return static_cast<std::uint16_t>(static_cast<unsigned char>(b[at]) | (static_cast<unsigned char>(b[at + 1]) << 8));
}
float lef32(const std::string& b, std::size_t at) {
    float f;
    std::memcpy(&f, b.data() + at, 4);  // the test machine is little-endian
    return f;
}

C3dReadOptions quiet(std::vector<std::string>* sink = nullptr) {
    C3dReadOptions o;
    o.warn = [sink](const std::string& s) {
        if (sink) sink->push_back(s);
    };
    return o;
}

std::int64_t valid_samples(const Take& t) {
    std::int64_t n = 0;
    for (const auto& f : t.frames) n += f.valid_count();
    return n;
}

/// Largest |a - b| over samples valid in both; fails the test if validity differs.
double max_difference(const Take& a, const Take& b) {
    EXPECT_EQ(a.frame_count(), b.frame_count());
    EXPECT_EQ(a.marker_count(), b.marker_count());
    double m = 0;
    for (std::size_t f = 0; f < a.frames.size() && f < b.frames.size(); ++f)
        for (int i = 0; i < a.marker_count() && i < b.marker_count(); ++i) {
            EXPECT_EQ(a.frames[f].valid(i), b.frames[f].valid(i)) << "frame " << f << " point " << i;
            if (a.frames[f].valid(i) && b.frames[f].valid(i))
                m = std::max(m, (a.frames[f].P.row(i) - b.frames[f].P.row(i)).cwiseAbs().maxCoeff());
        }
    return m;
}

/// A generated take with occlusion gaps, residuals, events, timecode and analog data.
Take generated_take(int markers, int frames, double rate) {
    Take t;
    std::vector<std::string> names;
    for (int i = 0; i < markers; ++i) names.push_back(std::string("m") + std::to_string(i) + (i % 3 == 0 ? ":lip" : ""));
    t.layout = MarkerLayout::from_names(names);
    t.rate_hz = rate;
    t.first_frame = 7;
    t.units = "mm";
    std::mt19937 rng(42);
    std::uniform_real_distribution<double> u(-500, 500);
    for (int f = 0; f < frames; ++f) {
        MarkerFrame mf(markers);
        mf.index = t.first_frame + f;
        for (int i = 0; i < markers; ++i) {
            const bool gap = (i == 1 && f >= 10 && f < 20) || ((f * 7 + i) % 29 == 0);
            if (gap) continue;
            mf.set(i, Eigen::Vector3d(u(rng), u(rng), u(rng)));
            mf.residual[i] = static_cast<float>(0.01 * ((f + i) % 200));
        }
        t.frames.push_back(std::move(mf));
    }
    t.events.push_back({"Foot Strike", "Left", "heel contact", 0.25});
    t.events.push_back({"Foot Off", "Right", "", 0.5});
    Timecode tc;
    tc.hours = 10, tc.minutes = 59, tc.seconds = 58, tc.frames = 20;
    tc.standard = TimecodeStandard::PAL;
    tc.subframes_per_frame = 4;
    tc.subframe = 1;
    t.start_timecode = tc;
    AnalogData a;
    a.rate_hz = rate * 4;
    a.labels = {"EMG1", "Fz"};
    a.units = {"V", "N"};
    a.scale = {0.5, 2.0};
    a.offset = {0, 10};
    a.gen_scale = 1.0;
    a.samples.resize(frames * 4, 2);
    for (int r = 0; r < frames * 4; ++r) {
        a.samples(r, 0) = std::sin(r * 0.01);
        a.samples(r, 1) = 100.0 * std::cos(r * 0.02);
    }
    t.analog = a;
    t.metadata["c3d.description.m2"] = "left cheek";
    return t;
}

}  // namespace

TEST(C3dRoundTrip, GeneratedTakeReReadsIdentically) {
    const Take t = generated_take(12, 120, 100.0);
    const auto dir = test::temp_dir("c3d");
    write_c3d(dir / "g.c3d", t);
    std::vector<std::string> warnings;
    const Take r = read_c3d(dir / "g.c3d", quiet(&warnings));
    EXPECT_TRUE(warnings.empty()) << warnings.front();
    EXPECT_EQ(r.layout.names(), t.layout.names());
    EXPECT_EQ(r.rate_hz, t.rate_hz);
    EXPECT_EQ(r.first_frame, 7);
    EXPECT_EQ(r.units, "mm");
    ASSERT_EQ(r.frame_count(), t.frame_count());
    for (std::size_t f = 0; f < t.frames.size(); ++f) {
        EXPECT_EQ(r.frames[f].index, t.frames[f].index);
        for (int i = 0; i < t.marker_count(); ++i) {
            ASSERT_EQ(r.frames[f].state[i], t.frames[f].state[i]) << f << " " << i;
            if (!t.frames[f].valid(i)) continue;
            for (int k = 0; k < 3; ++k) EXPECT_EQ(r.frames[f].P(i, k), static_cast<float>(t.frames[f].P(i, k)));
            EXPECT_NEAR(r.frames[f].residual[i], t.frames[f].residual[i], 0.01);
        }
    }
    ASSERT_EQ(r.events.size(), 2u);
    EXPECT_EQ(r.events[0].label, "Foot Strike");
    EXPECT_EQ(r.events[0].context, "Left");
    EXPECT_EQ(r.events[0].description, "heel contact");
    EXPECT_NEAR(r.events[0].time_s, 0.25, 1e-5);
    EXPECT_NEAR(r.events[1].time_s, 0.5, 1e-5);
    ASSERT_TRUE(r.start_timecode);
    EXPECT_EQ(*r.start_timecode, *t.start_timecode);
    // Per-frame timecode: 4 capture frames per timecode frame.
    ASSERT_TRUE(r.frames[11].timecode);
    EXPECT_EQ(r.frames[11].timecode->to_string(), "10:59:58:23.0");
    ASSERT_TRUE(r.analog);
    EXPECT_EQ(r.analog->labels, t.analog->labels);
    EXPECT_EQ(r.analog->units, t.analog->units);
    EXPECT_DOUBLE_EQ(r.analog->rate_hz, 400.0);
    ASSERT_EQ(r.analog->samples.rows(), t.analog->samples.rows());
    EXPECT_LT((r.analog->samples - t.analog->samples).cwiseAbs().maxCoeff(), 1e-4);
    EXPECT_EQ(r.metadata.at("c3d.description.m2"), "left cheek");
}

TEST(C3dRoundTrip, FilledSamplesStayFilled) {
    // Measured (residual 0 included), filled, predicted, rejected and occluded samples.
    Take t;
    t.layout = MarkerLayout::from_names({"a", "b", "c", "d", "e"});
    t.rate_hz = 100;
    for (int f = 0; f < 4; ++f) {
        MarkerFrame mf(5);
        mf.index = f + 1;
        mf.set(0, Eigen::Vector3d(1, 2, 3 + f));
        mf.residual[0] = 0.0f;
        mf.set(1, Eigen::Vector3d(4, 5, 6 + f), SampleState::Filled);
        mf.set(2, Eigen::Vector3d(7, 8, 9 + f), SampleState::Predicted);
        mf.set(3, Eigen::Vector3d(1, 1, 1), SampleState::Rejected);
        mf.set(4, Eigen::Vector3d(2, 2, 2 + f));
        mf.residual[4] = 0.8f;
        t.frames.push_back(std::move(mf));
    }
    const Take r = read_c3d_bytes(write_c3d_bytes(t), "filled.c3d", quiet());
    ASSERT_EQ(r.frame_count(), 4);
    for (int f = 0; f < 4; ++f) {
        const MarkerFrame& m = r.frames[static_cast<std::size_t>(f)];
        EXPECT_EQ(m.state[0], SampleState::Measured) << f;
        EXPECT_EQ(m.state[1], SampleState::Filled) << f;
        EXPECT_EQ(m.state[2], SampleState::Filled) << f;  // an estimate either way
        EXPECT_EQ(m.state[3], SampleState::Occluded) << f;
        EXPECT_EQ(m.state[4], SampleState::Measured) << f;
        EXPECT_NEAR(m.residual[4], 0.8, 0.01);
        EXPECT_DOUBLE_EQ(m.P(1, 2), 6.0 + f);
    }
}

TEST(C3dRoundTrip, WrittenFileHasConsistentHeaderAndParameters) {
    // Checked with raw byte reads, as another reader would see the file.
    const Take t = generated_take(300, 10, 60.0);  // > 255 labels: LABELS2
    const std::string b = write_c3d_bytes(t);
    ASSERT_EQ(b.size() % 512, 0u);
    EXPECT_EQ(static_cast<unsigned char>(b[1]), 0x50);
    const std::size_t pstart = (static_cast<unsigned char>(b[0]) - 1) * 512;
    EXPECT_EQ(static_cast<unsigned char>(b[pstart + 3]), 84);  // Intel
    const std::size_t pblocks = static_cast<unsigned char>(b[pstart + 2]);
    const std::size_t data_block = le16(b, 16);
    EXPECT_EQ(data_block, static_cast<unsigned char>(b[0]) + pblocks);
    EXPECT_EQ(le16(b, 2), 300);
    EXPECT_EQ(le16(b, 6), 7);
    EXPECT_EQ(le16(b, 8), 16);
    EXPECT_LT(lef32(b, 12), 0.f);
    EXPECT_EQ(lef32(b, 20), 60.f);
    EXPECT_EQ(le16(b, 4), 2 * 4);  // analog words per frame
    EXPECT_EQ(le16(b, 18), 4);
    EXPECT_EQ(le16(b, 298), 12345);
    EXPECT_EQ(le16(b, 300), 2);
    EXPECT_NEAR(lef32(b, 304), 0.25 + 6 / 60.0, 1e-6);  // header times count from frame 1
    EXPECT_EQ(b.substr(396, 4), "Foot");
    // Walk the parameter records by their offsets; find POINT:DATA_START, LABELS2.
    std::size_t pos = pstart + 4;
    bool saw_labels2 = false, saw_data_start = false;
    int records = 0;
    while (pos < pstart + pblocks * 512 && records < 1000) {
        const int nlen = static_cast<signed char>(b[pos]);
        if (nlen == 0) break;
        const std::string name = b.substr(pos + 2, static_cast<std::size_t>(std::abs(nlen)));
        const std::size_t off = le16(b, pos + 2 + name.size());
        if (name == "LABELS2") saw_labels2 = true;
        if (name == "DATA_START") {
            saw_data_start = true;
            EXPECT_EQ(le16(b, pos + 2 + name.size() + 2 + 2), data_block);
        }
        ++records;
        if (off == 0) break;
        pos += 2 + name.size() + off;
    }
    EXPECT_TRUE(saw_labels2);
    EXPECT_TRUE(saw_data_start);
    // Frame 0, point 0: raw x.
    const std::size_t d = (data_block - 1) * 512;
    EXPECT_EQ(lef32(b, d), static_cast<float>(t.frames[0].P(0, 0)));
    const Take r = read_c3d_bytes(b, "mem.c3d", quiet());
    EXPECT_EQ(r.layout.names(), t.layout.names());
}

TEST(C3dRoundTrip, MoreThan65535Frames) {
    Take t;
    t.layout = MarkerLayout::from_names({"a", "b"});
    t.rate_hz = 1000;
    const int n = 70001;
    for (int f = 0; f < n; ++f) {
        MarkerFrame mf(2);
        mf.set(0, Eigen::Vector3d(f, -f, 0.5 * f));
        if (f % 1000 != 0) mf.set(1, Eigen::Vector3d(1, 2, 3));
        t.frames.push_back(std::move(mf));
    }
    const std::string b = write_c3d_bytes(t);
    EXPECT_EQ(le16(b, 8), 65535);  // header saturates; the parameters carry the count
    std::vector<std::string> warnings;
    C3dReadOptions o = quiet(&warnings);
    o.zeros = C3dReadOptions::ZeroSamples::Valid;  // frame 0 measures marker a at the origin
    const Take r = read_c3d_bytes(b, "long.c3d", o);
    EXPECT_TRUE(warnings.empty());
    ASSERT_EQ(r.frame_count(), n);
    EXPECT_EQ(r.frames.back().P(0, 0), n - 1);
    EXPECT_EQ(r.frames.back().P(0, 1), -(n - 1));
    EXPECT_EQ(valid_samples(r), 2 * n - (n + 999) / 1000);
}

namespace {
const char* kSample01[] = {"Eb015pi", "Eb015pr", "Eb015vi", "Eb015vr", "Eb015si", "Eb015sr"};
const char* kSample02[] = {"pc_int", "pc_real", "dec_int", "dec_real", "sgi_int", "sgi_real"};
}  // namespace

TEST(C3dShared, Sample01SixVariantsAgree) {
    MOFRAG_SHARED_DATA_OR_SKIP(base_path, "c3d/sample_01__Eb015pi.c3d");
    const Take base = read_c3d(base_path, quiet());
    // README: 26 points x 450 frames at 50 Hz, 16 analog channels at 200 Hz, 3 header events.
    ASSERT_EQ(base.marker_count(), 26);
    ASSERT_EQ(base.frame_count(), 450);
    EXPECT_EQ(base.rate_hz, 50.0);
    ASSERT_TRUE(base.analog);
    EXPECT_EQ(base.analog->samples.cols(), 16);
    EXPECT_EQ(base.analog->rate_hz, 200.0);
    EXPECT_EQ(base.events.size(), 3u);
    const double int_step = std::abs(std::stod(base.metadata.at("c3d.point_scale")));
    for (const char* v : kSample01) {
        SCOPED_TRACE(v);
        MOFRAG_SHARED_DATA_OR_SKIP(p, std::string("c3d/sample_01__") + v + ".c3d");
        std::vector<std::string> warnings;
        const Take t = read_c3d(p, quiet(&warnings));
        EXPECT_TRUE(warnings.empty()) << warnings.front();
        EXPECT_EQ(t.layout.names(), base.layout.names());
        EXPECT_EQ(valid_samples(t), valid_samples(base));
        EXPECT_LE(max_difference(t, base), int_step * 0.51);  // integer rounding
        EXPECT_EQ(t.events.size(), 3u);
        for (std::size_t e = 0; e < t.events.size() && e < base.events.size(); ++e) {
            EXPECT_EQ(t.events[e].label, base.events[e].label);
            EXPECT_NEAR(t.events[e].time_s, base.events[e].time_s, 1e-4);
        }
        ASSERT_TRUE(t.analog);
        ASSERT_EQ(t.analog->samples.rows(), base.analog->samples.rows());
        const double a_scale = std::abs(base.analog->scale[0] * base.analog->gen_scale);
        EXPECT_LE((t.analog->samples - base.analog->samples).cwiseAbs().maxCoeff(), 1e-3 * a_scale + 1e-6 +
                                                                                      0.51 * a_scale);
    }
}

TEST(C3dShared, Sample02SixVariantsAgree) {
    MOFRAG_SHARED_DATA_OR_SKIP(base_path, "c3d/sample_02__pc_real.c3d");
    const Take base = read_c3d(base_path, quiet());
    ASSERT_EQ(base.marker_count(), 36);  // README: 36 x 89 @ 50 Hz, POINT:LABELS holds 75 entries
    ASSERT_EQ(base.frame_count(), 89);
    EXPECT_EQ(base.rate_hz, 50.0);
    for (const char* v : kSample02) {
        SCOPED_TRACE(v);
        MOFRAG_SHARED_DATA_OR_SKIP(p, std::string("c3d/sample_02__") + v + ".c3d");
        const Take t = read_c3d(p, quiet());
        EXPECT_EQ(t.layout.names(), base.layout.names());
        EXPECT_EQ(valid_samples(t), valid_samples(base));
        // Integer variants: within one POINT:SCALE step (some converters truncated).
        const double s = std::abs(std::stod(t.metadata.at("c3d.point_scale")));
        EXPECT_LE(max_difference(t, base), (t.metadata.at("c3d.storage") == "integer" ? s * 1.01 : 1e-3));
        // README: the DEC integer variant's header declares 8 events, the others 9.
        EXPECT_EQ(t.events.size(), std::string(v) == "dec_int" ? 8u : 9u);
        ASSERT_TRUE(t.analog);
        EXPECT_EQ(t.analog->samples.cols(), 16);
        EXPECT_EQ(t.analog->rate_hz, 200.0);
    }
}

TEST(C3dShared, Sample08MovedParameterBlocksEqualSample01) {
    MOFRAG_SHARED_DATA_OR_SKIP(base_path, "c3d/sample_01__Eb015pi.c3d");
    const Take base = read_c3d(base_path, quiet());
    for (const char* v : {"EB015PI", "TESTAPI", "TESTBPI", "TESTCPI", "TESTDPI"}) {
        SCOPED_TRACE(v);
        MOFRAG_SHARED_DATA_OR_SKIP(p, std::string("c3d/sample_08__") + v + ".c3d");
        C3dInfo info;
        const Take t = read_c3d_bytes_info(slurp(p), p, quiet(), &info);
        EXPECT_EQ(t.layout.names(), base.layout.names());
        EXPECT_EQ(valid_samples(t), valid_samples(base));
        EXPECT_EQ(max_difference(t, base), 0.0);  // same integer data
        EXPECT_EQ(t.events.size(), 3u);
        if (std::string(v) == "TESTBPI") {
            EXPECT_EQ(info.parameter_block, 11);
        }
        if (std::string(v) == "TESTDPI") {
            EXPECT_EQ(info.parameter_block, 7);
        }
        if (std::string(v) != "EB015PI" && std::string(v) != "TESTAPI") {
            EXPECT_EQ(info.data_block, 20);
        }
    }
}

TEST(C3dShared, Sample18LenientWarnsStrictThrows) {
    MOFRAG_SHARED_DATA_OR_SKIP(p, "c3d/sample_18__bad_parameter_section.c3d");
    std::vector<std::string> warnings;
    const Take t = read_c3d(p, quiet(&warnings));
    EXPECT_FALSE(warnings.empty());
    for (auto& w : warnings) EXPECT_EQ(w.find('\n'), std::string::npos);
    // README: 45 points x 332 frames at 120 Hz, 32 analog channels at 1200 Hz.
    EXPECT_EQ(t.marker_count(), 45);
    EXPECT_EQ(t.frame_count(), 332);
    EXPECT_EQ(t.rate_hz, 120.0);
    ASSERT_TRUE(t.analog);
    EXPECT_EQ(t.analog->samples.cols(), 32);
    EXPECT_EQ(t.analog->rate_hz, 1200.0);
    C3dReadOptions strict = quiet();
    strict.strict = true;
    EXPECT_THROW(read_c3d(p, strict), FormatError);
}

TEST(C3dShared, Sample04SubjectPrefixedLabelsAndEvents) {
    MOFRAG_SHARED_DATA_OR_SKIP(p, "c3d/sample_04__sub_labels.c3d");
    const Take t = read_c3d(p, quiet());
    EXPECT_EQ(t.metadata.at("c3d.processor"), "DEC");
    ASSERT_EQ(t.marker_count(), 114);
    EXPECT_EQ(t.frame_count(), 333);
    EXPECT_EQ(t.rate_hz, 60.0);
    EXPECT_EQ(t.layout[0].name, "Matt:C7");
    int prefixed = 0;
    for (const auto& n : t.layout.names()) prefixed += n.rfind("Matt:", 0) == 0 ? 1 : 0;
    EXPECT_GT(prefixed, 30);
    ASSERT_TRUE(t.analog);
    EXPECT_EQ(t.analog->samples.cols(), 36);
    EXPECT_EQ(t.analog->rate_hz, 1200.0);
    EXPECT_EQ(t.events.size(), 8u);
    for (const auto& e : t.events) {
        EXPECT_FALSE(e.label.empty());
        EXPECT_GE(e.time_s, 0.0);
        EXPECT_LE(e.time_s, t.duration_s());
    }
}

TEST(C3dShared, Sample23EventGroup) {
    MOFRAG_SHARED_DATA_OR_SKIP(p, "c3d/sample_23__Vicon_analysis.c3d");
    C3dInfo info;
    const Take t = read_c3d_bytes_info(slurp(p), p, quiet(), &info);
    EXPECT_EQ(info.parameter_block, 3);  // README: parameters at block 3
    ASSERT_EQ(t.marker_count(), 89);
    EXPECT_EQ(t.frame_count(), 694);
    EXPECT_EQ(t.rate_hz, 120.0);
    ASSERT_TRUE(t.analog);
    EXPECT_EQ(t.analog->samples.cols(), 34);
    EXPECT_EQ(t.analog->rate_hz, 1800.0);
    ASSERT_EQ(t.events.size(), 17u);
    for (const auto& e : t.events) {
        EXPECT_FALSE(e.label.empty());
        EXPECT_TRUE(e.context == "Left" || e.context == "Right" || e.context == "General") << e.context;
        EXPECT_GE(e.time_s, 0.0);
        EXPECT_LE(e.time_s, t.duration_s() + 1.0);
    }
    for (const char* g : {"SUBJECTS", "EVENT", "EVENT_CONTEXT", "ANALYSIS"})
        EXPECT_NE(std::find(info.groups.begin(), info.groups.end(), g), info.groups.end()) << g;
}

TEST(C3dShared, Sample29FacialCaptureWithRealOcclusions) {
    MOFRAG_SHARED_DATA_OR_SKIP(p, "c3d/sample_29__Facial-Sing.c3d");
    std::vector<std::string> warnings;
    C3dReadOptions strict = quiet(&warnings);
    strict.strict = true;  // the missing description byte is not an error: offsets decide
    const Take t = read_c3d(p, strict);
    ASSERT_EQ(t.marker_count(), 38);
    ASSERT_EQ(t.frame_count(), 3000);
    EXPECT_EQ(t.rate_hz, 100.0);
    EXPECT_FALSE(t.analog);
    EXPECT_TRUE(t.events.empty());
    int root = 0, section = 0, unlabeled = 0;
    for (const auto& n : t.layout.names()) {
        root += n.rfind("root-", 0) == 0;
        section += n.rfind("section", 0) == 0;
        unlabeled += n == "Unlabeled1";
    }
    EXPECT_EQ(root, 6);
    EXPECT_EQ(section, 31);
    EXPECT_EQ(unlabeled, 1);
    const std::int64_t valid = valid_samples(t);
    EXPECT_LT(valid, 38 * 3000);
    EXPECT_GT(valid, 38 * 3000 / 2);
    // A real gap: some face marker missing for several consecutive frames, then back.
    bool gap = false;
    for (int i = 0; i < 38 && !gap; ++i) {
        int run = 0;
        bool seen_valid = false;
        for (const auto& f : t.frames) {
            if (f.valid(i)) {
                if (seen_valid && run >= 3) gap = true;
                seen_valid = true;
                run = 0;
            } else {
                ++run;
            }
        }
    }
    EXPECT_TRUE(gap);
    // Head markers are near-rigid: their mutual distance varies by well under a millimetre.
    const int a = *t.layout.index_of("root-1"), b = *t.layout.index_of("root-2");
    double s = 0, s2 = 0;
    int n = 0;
    for (const auto& f : t.frames)
        if (f.valid(a) && f.valid(b)) {
            const double d = (f.P.row(a) - f.P.row(b)).norm();
            s += d, s2 += d * d, ++n;
        }
    ASSERT_GT(n, 100);
    const double sd = std::sqrt(std::max(0.0, s2 / n - (s / n) * (s / n)));
    EXPECT_LT(sd, 1.0);
    EXPECT_GT(s / n, 5.0);
}

TEST(C3dShared, RawByteDecodeMatchesReader) {
    // Decode by hand: Intel float sample_29 and DEC float sample_01 (VAX F-float words).
    MOFRAG_SHARED_DATA_OR_SKIP(p29, "c3d/sample_29__Facial-Sing.c3d");
    const std::string b = slurp(p29);
    const Take t = read_c3d(p29, quiet());
    const std::size_t data = (le16(b, 16) - 1) * 512u;
    const std::size_t points = le16(b, 2);
    ASSERT_EQ(points, 38u);
    int checked = 0;
    for (std::size_t f : {0u, 10u, 1234u, 2999u})
        for (std::size_t i : {0u, 7u, 37u}) {
            const std::size_t at = data + (f * points + i) * 16;
            const float w = lef32(b, at + 12);
            EXPECT_EQ(t.frames[f].valid(static_cast<int>(i)), w >= 0) << f << " " << i;
            if (w < 0) continue;
            EXPECT_EQ(t.frames[f].P(i, 0), lef32(b, at));
            EXPECT_EQ(t.frames[f].P(i, 2), lef32(b, at + 8));
            ++checked;
        }
    EXPECT_GT(checked, 4);

    MOFRAG_SHARED_DATA_OR_SKIP(pv, "c3d/sample_01__Eb015vr.c3d");
    const std::string v = slurp(pv);
    const Take tv = read_c3d(pv, quiet());
    auto vax = [&](std::size_t at) {
        // VAX F: 16-bit words swapped; then sign, exponent bias 128, 0.1 hidden bit.
        const std::uint32_t w0 = le16(v, at), w1 = le16(v, at + 2);
        const std::uint32_t bits = (w0 << 16) | w1;
        const int e = static_cast<int>((bits >> 23) & 0xff);
        if (e == 0) return 0.0;
        const double m = 0.5 + static_cast<double>(bits & 0x7fffff) / (1 << 24);
        return ((bits >> 31) ? -1.0 : 1.0) * std::ldexp(m, e - 128);
    };
    const std::size_t vdata = (le16(v, 16) - 1) * 512u;
    const std::size_t vpoints = le16(v, 2), analog_words = le16(v, 4);
    EXPECT_EQ(vax(20), 50.0);  // header frame rate, README: 50 Hz
    for (std::size_t f : {0u, 100u, 449u})
        for (std::size_t i : {0u, 5u, 25u}) {
            const std::size_t at = vdata + f * (vpoints * 4 + analog_words) * 4 + i * 16;
            if (vax(at + 12) < 0) continue;
            EXPECT_FLOAT_EQ(static_cast<float>(tv.frames[f].P(i, 0)), static_cast<float>(vax(at)));
            EXPECT_FLOAT_EQ(static_cast<float>(tv.frames[f].P(i, 1)), static_cast<float>(vax(at + 4)));
        }
}

TEST(C3dShared, EveryFileReReadsAfterWrite) {
    for (const char* name : {"sample_01__Eb015vi.c3d", "sample_02__sgi_real.c3d", "sample_04__sub_labels.c3d",
                             "sample_23__Vicon_analysis.c3d", "sample_29__Facial-Sing.c3d"}) {
        SCOPED_TRACE(name);
        MOFRAG_SHARED_DATA_OR_SKIP(p, std::string("c3d/") + name);
        const Take t = read_c3d(p, quiet());
        std::vector<std::string> warnings;
        const Take r = read_c3d_bytes(write_c3d_bytes(t), "rt.c3d", quiet(&warnings));
        EXPECT_TRUE(warnings.empty());
        EXPECT_EQ(r.layout.names(), t.layout.names());
        EXPECT_EQ(r.rate_hz, t.rate_hz);
        EXPECT_EQ(r.first_frame, t.first_frame);
        EXPECT_EQ(valid_samples(r), valid_samples(t));
        EXPECT_LT(max_difference(r, t), 1e-3);
        const double scale = std::abs(std::stod(t.metadata.at("c3d.point_scale")));
        for (std::size_t f = 0; f < t.frames.size(); f += 37)
            for (int i = 0; i < t.marker_count(); ++i)
                if (t.frames[f].valid(i)) {
                    // A measurement is written with at least one residual unit (0 marks an estimate).
                    const double want = std::max(static_cast<double>(t.frames[f].residual[i]), scale);
                    EXPECT_NEAR(r.frames[f].residual[i], want, scale * 0.51 + 1e-6);
                }
        ASSERT_EQ(r.events.size(), t.events.size());
        for (std::size_t e = 0; e < t.events.size(); ++e) {
            EXPECT_EQ(r.events[e].label, t.events[e].label);
            EXPECT_EQ(r.events[e].context, t.events[e].context);
            EXPECT_NEAR(r.events[e].time_s, t.events[e].time_s, 1e-4);
        }
        ASSERT_EQ(r.analog.has_value(), t.analog.has_value());
        if (t.analog) {
            EXPECT_EQ(r.analog->labels, t.analog->labels);
            const double tol = 1e-5 * std::max(1.0, t.analog->samples.cwiseAbs().maxCoeff());
            EXPECT_LE((r.analog->samples - t.analog->samples).cwiseAbs().maxCoeff(), tol);
        }
    }
}

TEST(C3dBadInput, EmptyTruncatedAndGarbage) {
    const auto dir = test::temp_dir("c3dbad");
    {
        std::ofstream(dir / "empty.c3d", std::ios::binary);
    }
    EXPECT_THROW(read_c3d(dir / "empty.c3d", quiet()), FormatError);
    EXPECT_THROW(read_c3d(dir / "missing.c3d", quiet()), IoError);
    EXPECT_THROW(read_c3d_bytes(std::string(100, 'x'), "short.c3d", quiet()), FormatError);
    std::mt19937 rng(7);
    for (int k = 0; k < 200; ++k) {
        std::string g(512 * (1 + k % 5), '\0');
        for (auto& c : g) c = static_cast<char>(rng());
        if (k % 2) g[1] = 0x50;  // looks like a C3D to the first check
        if (k % 4 == 1) g[0] = 2;
        try {
            (void)read_c3d_bytes(g, "garbage.c3d", quiet());
        } catch (const FormatError&) {
        }
    }
    EXPECT_THROW(read_c3d_bytes(std::string(2048, '\x7f'), "garbage.c3d", quiet()), FormatError);

    const Take t = generated_take(5, 100, 50.0);
    const std::string full = write_c3d_bytes(t);
    // Cut inside the parameter section and inside the data.
    EXPECT_THROW(read_c3d_bytes(full.substr(0, 600), "cut.c3d", quiet()), FormatError);
    std::vector<std::string> warnings;
    const std::size_t data_at = (le16(full, 16) - 1) * 512u;
    const std::size_t frame_bytes = (5 * 4 + 2 * 4) * 4;
    const Take cut = read_c3d_bytes(full.substr(0, data_at + 40 * frame_bytes + 7), "cut.c3d", quiet(&warnings));
    EXPECT_EQ(cut.frame_count(), 40);
    EXPECT_EQ(warnings.size(), 1u);
    C3dReadOptions strict = quiet();
    strict.strict = true;
    EXPECT_THROW(read_c3d_bytes(full.substr(0, data_at + 40 * frame_bytes + 7), "cut.c3d", strict), FormatError);
    try {
        read_c3d_bytes(full.substr(0, data_at + 40 * frame_bytes), "cut.c3d", strict);
    } catch (const FormatError& e) {
        EXPECT_NE(std::string(e.what()).find("cut.c3d"), std::string::npos);
    }
}

TEST(C3dBadInput, HugeHeaderCountsDoNotAllocate) {
    // 65535 points x 65535 frames declared in a 3-block file: bounded by the file size.
    Take t = generated_take(2, 3, 50.0);
    std::string b = write_c3d_bytes(t);
    b[2] = '\xff', b[3] = '\xff';
    b[8] = '\xff', b[9] = '\xff';
    EXPECT_THROW(
        {
            C3dReadOptions s = quiet();
            s.strict = true;
            read_c3d_bytes(b, "huge.c3d", s);
        },
        FormatError);
    const Take r = read_c3d_bytes(b, "huge.c3d", quiet());
    EXPECT_LE(r.frame_count(), 1);
}

TEST(C3dStream, FlushedFramesSurviveSigkill) {
    const auto dir = test::temp_dir("c3dstream");
    const auto path = dir / "live.c3d";
    const MarkerLayout layout = MarkerLayout::from_names({"a", "b", "c"});
    const int flushed = 250;
    const pid_t pid = fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) {
        C3dStreamWriter w;
        Timecode tc;
        tc.hours = 1, tc.standard = TimecodeStandard::PAL, tc.subframes_per_frame = 4;
        w.open(path, layout, 100.0, tc);
        for (int f = 0; f < flushed + 10; ++f) {
            if (f == flushed) w.flush();
            MarkerFrame mf(3);
            mf.set(0, Eigen::Vector3d(f, 0, 0));
            if (f % 5) mf.set(1, Eigen::Vector3d(0, f, 0));
            mf.set(2, Eigen::Vector3d(0, 0, f));
            mf.residual[2] = 0.5f;
            w.append(mf);
        }
        raise(SIGKILL);  // no close(), no destructors
        _exit(0);
    }
    int status = 0;
    waitpid(pid, &status, 0);
    ASSERT_TRUE(WIFSIGNALED(status));
    std::vector<std::string> warnings;
    C3dReadOptions o = quiet(&warnings);
    o.zeros = C3dReadOptions::ZeroSamples::Valid;  // frame 0 measures markers a and c at the origin
    const Take r = read_c3d(path, o);
    EXPECT_GE(r.frame_count(), flushed);
    EXPECT_LE(r.frame_count(), flushed + 10);
    ASSERT_GE(r.frame_count(), 1);
    for (std::int64_t f = 0; f < r.frame_count(); ++f) {
        EXPECT_EQ(r.frames[f].P(0, 0), f);
        EXPECT_EQ(r.frames[f].valid(1), f % 5 != 0);
        EXPECT_NEAR(r.frames[f].residual[2], 0.5, 0.01);
    }
    ASSERT_TRUE(r.start_timecode);
    EXPECT_EQ(r.start_timecode->hours, 1);
    EXPECT_EQ(r.frames[8].timecode->frames, 2);
}

TEST(C3dStream, AddedPointsKeepEveryFrameAndSurviveSigkill) {
    const auto dir = test::temp_dir("c3dwiden");
    const auto path = dir / "grow.c3d";
    const pid_t pid = fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) {
        // 2 points for 300 frames, 3 from frame 300, 5 from frame 600; flushed, then killed.
        C3dStreamWriter w;
        w.open(path, MarkerLayout::from_names({"a", "b"}), 100.0, std::nullopt, 7);
        for (int f = 0; f < 900; ++f) {
            if (f == 300) w.widen(MarkerLayout::from_names({"a", "b", "c"}));
            if (f == 600) w.widen(MarkerLayout::from_names({"a", "b", "c", "d", "e"}));
            const int n = f < 300 ? 2 : f < 600 ? 3 : 5;
            MarkerFrame mf(n);
            for (int i = 0; i < n; ++i)
                if ((f + i) % 4) mf.set(i, Eigen::Vector3d(i, f, 1));
            w.append(mf);
        }
        w.flush();
        raise(SIGKILL);  // no close(), no destructors
        _exit(0);
    }
    int status = 0;
    waitpid(pid, &status, 0);
    ASSERT_TRUE(WIFSIGNALED(status));
    EXPECT_FALSE(std::filesystem::exists(dir / "grow.c3d.tmp"));
    std::vector<std::string> warnings;
    const Take r = read_c3d(path, quiet(&warnings));
    ASSERT_EQ(r.layout.names(), (std::vector<std::string>{"a", "b", "c", "d", "e"}));
    ASSERT_EQ(r.frame_count(), 900);
    EXPECT_EQ(r.first_frame, 7);
    for (int f = 0; f < 900; ++f) {
        const int n = f < 300 ? 2 : f < 600 ? 3 : 5;
        for (int i = 0; i < 5; ++i) {
            const bool want = i < n && (f + i) % 4 != 0;
            ASSERT_EQ(r.frames[static_cast<std::size_t>(f)].valid(i), want) << "frame " << f << " point " << i;
            if (want) {
                EXPECT_EQ(r.frames[static_cast<std::size_t>(f)].P(i, 1), f);
            }
        }
    }
    C3dStreamWriter bad;
    bad.open(dir / "bad.c3d", MarkerLayout::from_names({"a", "b"}), 100.0);
    EXPECT_THROW(bad.widen(MarkerLayout::from_names({"x", "b", "c"})), Error) << "only appended points";
}

TEST(C3dStream, CloseFinalisesAndMatchesBatchReader) {
    const auto dir = test::temp_dir("c3dstream");
    const Take t = generated_take(4, 1000, 120.0);
    {
        C3dStreamWriter w;
        w.open(dir / "s.c3d", t.layout, t.rate_hz, std::nullopt, t.first_frame);
        for (const auto& f : t.frames) w.append(f);
        w.close();
        EXPECT_FALSE(w.is_open());
    }
    std::vector<std::string> warnings;
    C3dReadOptions strict = quiet(&warnings);
    strict.strict = true;
    const Take r = read_c3d(dir / "s.c3d", strict);
    EXPECT_EQ(r.frame_count(), 1000);
    EXPECT_EQ(r.first_frame, t.first_frame);
    EXPECT_EQ(r.layout.names(), t.layout.names());
    EXPECT_LT(max_difference(r, t), 1e-3);
    EXPECT_EQ(std::filesystem::file_size(dir / "s.c3d") % 512, 0u);
}

namespace {

/// Byte range [begin, end) of the data of parameter `name` (first match), walking the
/// records by their offsets as another reader would.
std::pair<std::size_t, std::size_t> parameter_data(const std::string& b, const std::string& name) {
    const std::size_t pstart = (static_cast<unsigned char>(b[0]) - 1) * 512;
    std::size_t pos = pstart + 4;
    for (int records = 0; records < 10000 && pos + 4 < b.size(); ++records) {
        const int nlen = static_cast<signed char>(b[pos]);
        const int gid = static_cast<signed char>(b[pos + 1]);
        if (nlen == 0 || gid == 0) break;
        const std::size_t len = static_cast<std::size_t>(std::abs(nlen));
        const std::size_t off_at = pos + 2 + len;
        if (gid > 0 && b.substr(pos + 2, len) == name) {
            const std::size_t body = off_at + 2;
            const int type = static_cast<signed char>(b[body]);
            const std::size_t nd = static_cast<unsigned char>(b[body + 1]);
            std::size_t count = 1;
            for (std::size_t d = 0; d < nd; ++d) count *= static_cast<unsigned char>(b[body + 2 + d]);
            const std::size_t data = body + 2 + nd;
            return {data, data + count * static_cast<std::size_t>(std::abs(type))};
        }
        const std::size_t off = le16(b, off_at);
        if (off == 0) break;
        pos = off_at + off;
    }
    return {0, 0};
}

}  // namespace

TEST(C3dVendorQuirks, LabelsPastTheDeclaredParameterBlocksAreRead) {
    // A writer that declares one parameter block too few: the chain of records goes on
    // into the next block, where the point labels are. Read as stored, every label is there.
    Take t;
    std::vector<std::string> names;
    for (int i = 0; i < 40; ++i) names.push_back("face_marker_with_a_long_name_" + std::to_string(100 + i));
    t.layout = MarkerLayout::from_names(names);
    t.rate_hz = 100;
    for (int f = 0; f < 5; ++f) {
        MarkerFrame mf(40);
        for (int i = 0; i < 40; ++i) mf.set(i, Eigen::Vector3d(i, f, 1000 + i));
        t.frames.push_back(std::move(mf));
    }
    std::string b = write_c3d_bytes(t);
    const std::size_t pstart = (static_cast<unsigned char>(b[0]) - 1) * 512;
    const auto [lb, le] = parameter_data(b, "LABELS");
    ASSERT_GT(le, lb);
    // Declare the blocks up to the one where the labels begin: the labels run past it.
    const std::size_t declared = (lb - pstart) / 512 + 1;
    ASSERT_LT(pstart + declared * 512, le) << "the labels must straddle the declared end";
    ASSERT_LT(declared, static_cast<std::size_t>(static_cast<unsigned char>(b[pstart + 2])));
    b[pstart + 2] = static_cast<char>(declared);
    std::vector<std::string> warnings;
    const Take r = read_c3d_bytes(b, "short_blocks.c3d", quiet(&warnings));
    EXPECT_EQ(r.layout.names(), t.layout.names());
    ASSERT_EQ(r.frame_count(), 5);
    EXPECT_EQ(r.frames[4].P(39, 2), 1039.f);
    bool said = false;
    for (const auto& w : warnings) said = said || w.find("parameters continue past the") != std::string::npos;
    EXPECT_TRUE(said) << "one warning names the short block count";
}

TEST(C3dVendorQuirks, AnalogChannelsFromUsedAndRateWhenTheHeaderRatioIsWrong) {
    // 16 channels at twice the point rate (32 analog words a frame); the header's
    // samples-per-channel word says 16, which would make 2 channels of 16 samples.
    Take t = generated_take(6, 30, 100.0);
    AnalogData a;
    a.rate_hz = 200;
    a.gen_scale = 1.0;
    a.samples.resize(60, 16);
    for (int c = 0; c < 16; ++c) {
        a.labels.push_back("ch" + std::to_string(c + 1));
        a.units.push_back("V");
        a.scale.push_back(0.01);
        a.offset.push_back(0);
        for (int r = 0; r < 60; ++r) a.samples(r, c) = std::round(100 * std::sin(0.1 * r + c)) * 0.01;
    }
    t.analog = a;
    std::string b = write_c3d_bytes(t);
    ASSERT_EQ(le16(b, 4), 32);
    ASSERT_EQ(le16(b, 18), 2);
    b[18] = 16;
    b[19] = 0;
    std::vector<std::string> warnings;
    const Take r = read_c3d_bytes(b, "header_ratio.c3d", quiet(&warnings));
    ASSERT_TRUE(r.analog);
    EXPECT_EQ(r.analog->samples.cols(), 16);
    EXPECT_EQ(r.analog->labels, a.labels);
    EXPECT_DOUBLE_EQ(r.analog->rate_hz, 200.0);
    ASSERT_EQ(r.analog->samples.rows(), 60);
    EXPECT_LT((r.analog->samples - a.samples).cwiseAbs().maxCoeff(), 1e-4);
    EXPECT_LT(max_difference(r, t), 1e-3);
    ASSERT_FALSE(warnings.empty());
    // Strict mode refuses the file: its header breaks the rule.
    C3dReadOptions strict = quiet();
    strict.strict = true;
    EXPECT_THROW(read_c3d_bytes(b, "header_ratio.c3d", strict), FormatError);
}
