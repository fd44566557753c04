// C3D conformance: residual sign, labels past their record, labels as stored, samples at
// (0, 0, 0), 8-bit text, gaps. Files are generated here and patched byte by byte, so the
// expected values are the bytes that were put in.
#include <gtest/gtest.h>

#include <cstring>
#include <nlohmann/json.hpp>

#include "core/error.h"
#include "replay/c3d.h"
#include "replay/inspect.h"
#include "replay/json_file.h"
#include "replay/trc.h"
#include "tests/support/test_support.h"

using namespace mofrag;
using namespace mofrag::replay;

namespace {

std::uint16_t le16(const std::string& b, std::size_t at) {
    return static_cast<std::uint16_t>(static_cast<unsigned char>(b[at]) | (static_cast<unsigned char>(b[at + 1]) << 8));
}
void put16(std::string& b, std::size_t at, std::uint16_t v) {
    b[at] = static_cast<char>(v & 0xff);
    b[at + 1] = static_cast<char>(v >> 8);
}
void putf32(std::string& b, std::size_t at, float f) { std::memcpy(b.data() + at, &f, 4); }  // little-endian machine

C3dReadOptions quiet(std::vector<std::string>* sink = nullptr) {
    C3dReadOptions o;
    o.warn = [sink](const std::string& s) {
        if (sink) sink->push_back(s);
    };
    return o;
}

/// `markers` markers named by `names` over `frames` frames, every sample measured at a
/// position with no zero coordinate.
Take plain_take(const std::vector<std::string>& names, int frames) {
    Take t;
    t.layout = MarkerLayout::from_names(names);
    t.rate_hz = 100;
    t.first_frame = 1;
    for (int f = 0; f < frames; ++f) {
        MarkerFrame mf(t.marker_count());
        mf.index = 1 + f;
        for (int i = 0; i < t.marker_count(); ++i) mf.set(i, Eigen::Vector3d(10 + i, 20 + f, 30 + i + f));
        t.frames.push_back(std::move(mf));
    }
    return t;
}

/// Byte of the residual word of point `i` in frame `f` of an Intel float file without analog data.
std::size_t residual_at(const std::string& b, int f, int i) {
    EXPECT_EQ(le16(b, 4), 0u) << "no analog words expected";
    const std::size_t data = (le16(b, 16) - 1u) * 512u, points = le16(b, 2);
    return data + (static_cast<std::size_t>(f) * points + static_cast<std::size_t>(i)) * 16 + 12;
}

/// Byte of the name of the parameter record `name` (group id > 0), found by its layout:
/// name length, group id, name.
std::size_t parameter_name_at(const std::string& b, const std::string& name) {
    const std::size_t pstart = (static_cast<unsigned char>(b[0]) - 1u) * 512u;
    for (std::size_t at = b.find(name, pstart); at != std::string::npos; at = b.find(name, at + 1))
        if (at >= 2 && static_cast<unsigned char>(b[at - 2]) == name.size() && static_cast<signed char>(b[at - 1]) > 0)
            return at;
    ADD_FAILURE() << "no parameter " << name;
    return 0;
}

std::vector<std::string> names(int n, const char* prefix) {
    std::vector<std::string> out;
    for (int i = 0; i < n; ++i) out.push_back(prefix + std::to_string(i + 1));
    return out;
}

bool contains(const std::vector<std::string>& lines, const std::string& part) {
    for (const auto& l : lines)
        if (l.find(part) != std::string::npos) return true;
    return false;
}

}  // namespace

TEST(C3dConformance, FloatResidualValidByItsSign) {
    std::string b = write_c3d_bytes(plain_take({"a", "b", "c"}, 3));
    putf32(b, residual_at(b, 1, 0), 1.7e38f);   // huge, non-negative: valid
    putf32(b, residual_at(b, 1, 1), -1.7e38f);  // negative: occluded
    putf32(b, residual_at(b, 1, 2), 0.0f);
    const Take t = read_c3d_bytes(b, "residual.c3d", quiet());
    ASSERT_EQ(t.frame_count(), 3);
    EXPECT_TRUE(t.frames[1].valid(0));
    EXPECT_DOUBLE_EQ(t.frames[1].P(0, 0), 10.0);
    EXPECT_DOUBLE_EQ(t.frames[1].P(0, 1), 21.0);
    EXPECT_FALSE(t.frames[1].valid(1));
    EXPECT_TRUE(t.frames[1].valid(2));
    EXPECT_TRUE(t.frames[0].valid(0));
}

TEST(C3dConformance, ZeroResidualMeansFilledOnlyWhenTheFileSaysSo) {
    Take t = plain_take({"a", "b", "c"}, 3);
    t.frames[1].state[1] = SampleState::Filled;
    std::string b = write_c3d_bytes(t);
    EXPECT_EQ(read_c3d_bytes(b, "ours.c3d", quiet()).frames[1].state[1], SampleState::Filled);
    // The same bytes from a writer without the MOFRAG group: residual 0 is a measurement.
    const std::size_t at = b.find("MOFRAG");
    ASSERT_NE(at, std::string::npos);
    b[at] = 'X';
    const Take other = read_c3d_bytes(b, "other.c3d", quiet());
    EXPECT_EQ(other.frames[1].state[1], SampleState::Measured);
    EXPECT_EQ(other.frames[1].state[0], SampleState::Measured);
}

TEST(C3dConformance, LabelsLongerThanTheirRecordAreRecovered) {
    const std::vector<std::string> want = names(30, "Marker");
    const std::string good = write_c3d_bytes(plain_take(want, 2));
    std::string b = good;
    // POINT:LABELS is name length, group, "LABELS", next-record offset, type, 2 dims, data.
    const std::size_t name = parameter_name_at(b, "LABELS");
    const std::size_t off_at = name + 6;
    ASSERT_EQ(static_cast<signed char>(b[off_at + 2]), -1);
    const std::size_t width = static_cast<unsigned char>(b[off_at + 4]);
    ASSERT_EQ(static_cast<unsigned char>(b[off_at + 5]), 30u);
    // The offset now ends the record after 27 labels, though all 30 are stored.
    put16(b, off_at, static_cast<std::uint16_t>(2 + 1 + 1 + 2 + 27 * width));
    std::vector<std::string> warnings;
    const Take t = read_c3d_bytes(b, "labels.c3d", quiet(&warnings));
    EXPECT_EQ(t.layout.names(), want);
    EXPECT_TRUE(contains(warnings, "LABELS")) << ::testing::PrintToString(warnings);
    // The records after it are read too.
    const Take ref = read_c3d_bytes(good, "good.c3d", quiet());
    EXPECT_EQ(t.rate_hz, ref.rate_hz);
    EXPECT_EQ(t.units, ref.units);
    EXPECT_EQ(t.frame_count(), ref.frame_count());

    C3dReadOptions strict = quiet();
    strict.strict = true;
    EXPECT_THROW(read_c3d_bytes(b, "labels.c3d", strict), FormatError);
}

TEST(C3dConformance, ZeroSamplesOccludedByDefault) {
    Take in = plain_take({"a", "b"}, 3);
    in.frames[1].set(0, Eigen::Vector3d::Zero());
    in.frames[2].set(1, Eigen::Vector3d(0, 0, 5));  // one zero coordinate is a position
    const std::string b = write_c3d_bytes(in);
    const Take t = read_c3d_bytes(b, "zeros.c3d", quiet());
    EXPECT_FALSE(t.frames[1].valid(0));
    EXPECT_TRUE(t.frames[1].valid(1));
    EXPECT_TRUE(t.frames[2].valid(1));
    EXPECT_TRUE(t.frames[0].valid(0));
}

TEST(C3dConformance, Latin1LabelsComeOutAsUtf8) {
    std::string b = write_c3d_bytes(plain_take({"Cafe", "Nase"}, 2));
    const std::size_t at = b.find("Cafe", (static_cast<unsigned char>(b[0]) - 1u) * 512u);
    ASSERT_NE(at, std::string::npos);
    b[at + 3] = static_cast<char>(0xe9);  // Latin-1 e acute
    std::vector<std::string> warnings;
    const Take t = read_c3d_bytes(b, "latin1.c3d", quiet(&warnings));
    EXPECT_EQ(t.layout.names()[0], "Caf\xc3\xa9");
    EXPECT_EQ(t.layout.names()[1], "Nase");
    EXPECT_NO_THROW((void)nlohmann::json(t.layout.names()).dump());
    EXPECT_TRUE(contains(warnings, "Latin-1")) << ::testing::PrintToString(warnings);
}

TEST(C3dConformance, Utf8LabelsKept) {
    const std::string b = write_c3d_bytes(plain_take({"Caf\xc3\xa9", "\xe5\x8f\xa3"}, 2));
    std::vector<std::string> warnings;
    const Take t = read_c3d_bytes(b, "utf8.c3d", quiet(&warnings));
    EXPECT_EQ(t.layout.names()[0], "Caf\xc3\xa9");
    EXPECT_EQ(t.layout.names()[1], "\xe5\x8f\xa3");
    EXPECT_FALSE(contains(warnings, "Latin-1"));
}

TEST(TrcConformance, Latin1LabelsComeOutAsUtf8) {
    const auto dir = mofrag::test::temp_dir("trc_latin1");
    const std::string text =
        "PathFileType\t4\t(X/Y/Z)\tx.trc\n"
        "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames\n"
        "100\t100\t1\t2\tmm\t100\t1\t1\n"
        "Frame#\tTime\tM\xfcnd\t\t\tNase\t\t\n"
        "\t\tX1\tY1\tZ1\tX2\tY2\tZ2\n"
        "\n"
        "1\t0\t1\t2\t3\t4\t5\t6\n";
    mofrag::test::write_file(dir / "x.trc", text);
    const Take t = read_trc(dir / "x.trc");
    ASSERT_EQ(t.marker_count(), 2);
    EXPECT_EQ(t.layout.names()[0], "M\xc3\xbcnd");
    EXPECT_NO_THROW((void)nlohmann::json(t.layout.names()).dump());
}

TEST(C3dConformance, LabelsAsStoredUnitsAndZeroCount) {
    Take in = plain_take({"AAAA", "BBBB", "CCCC"}, 4);
    in.frames[1].set(2, Eigen::Vector3d::Zero());
    in.frames[3].set(2, Eigen::Vector3d::Zero());
    std::string b = write_c3d_bytes(in);
    const std::size_t pstart = (static_cast<unsigned char>(b[0]) - 1u) * 512u;
    b.replace(b.find("BBBB", pstart), 4, "AAAA");  // a duplicate
    b.replace(b.find("CCCC", pstart), 4, "    ");  // an empty label
    b.replace(parameter_name_at(b, "UNITS"), 5, "UNITX");  // no POINT:UNITS any more

    std::vector<std::string> warnings;
    C3dInfo info;
    const Take t = read_c3d_bytes_info(b, "stored.c3d", quiet(&warnings), &info);
    EXPECT_EQ(info.labels, (std::vector<std::string>{"AAAA", "AAAA", ""}));
    EXPECT_EQ(t.layout.names(), (std::vector<std::string>{"AAAA", "AAAA_2", "POINT3"}));
    EXPECT_FALSE(info.has_units);
    EXPECT_TRUE(contains(warnings, "POINT:UNITS"));
    EXPECT_TRUE(contains(warnings, "repeats"));
    EXPECT_EQ(info.zero_samples, 2);
    EXPECT_FALSE(t.frames[1].valid(2));

    C3dReadOptions valid = quiet();
    valid.zeros = C3dReadOptions::ZeroSamples::Valid;
    C3dInfo info2;
    const Take v = read_c3d_bytes_info(b, "stored.c3d", valid, &info2);
    EXPECT_EQ(info2.zero_samples, 2);
    EXPECT_TRUE(v.frames[1].valid(2));
    EXPECT_TRUE(v.frames[3].valid(2));
    EXPECT_EQ(v.frames[1].P.row(2).norm(), 0.0);

    C3dInfo with_units;
    (void)read_c3d_bytes_info(write_c3d_bytes(in), "units.c3d", quiet(), &with_units);
    EXPECT_TRUE(with_units.has_units);
}

TEST(InspectReport, StoredLabelsUnitsZerosAndGaps) {
    Take in = plain_take({"AAAA", "BBBB", "CCCC"}, 10);
    in.first_frame = 20;
    for (int f = 0; f < 10; ++f) in.frames[f].index = 20 + f;
    // Marker 0: gaps at frames 2..4 and 7 (file frames 22..24, 27); marker 2 at the origin in frame 9.
    for (int f : {2, 3, 4, 7}) in.frames[f].state[0] = SampleState::Occluded;
    in.frames[9].set(2, Eigen::Vector3d::Zero());
    std::string b = write_c3d_bytes(in);
    const std::size_t pstart = (static_cast<unsigned char>(b[0]) - 1u) * 512u;
    b.replace(b.find("BBBB", pstart), 4, "AAAA");
    b.replace(parameter_name_at(b, "UNITS"), 5, "UNITX");
    const auto dir = mofrag::test::temp_dir("inspect_report");
    mofrag::test::write_file(dir / "take.c3d", b);

    const nlohmann::json j = inspect_file(dir / "take.c3d");
    EXPECT_EQ(j["labels"], nlohmann::json({"AAAA", "AAAA", "CCCC"}));
    EXPECT_EQ(j["names"], nlohmann::json({"AAAA", "AAAA_2", "CCCC"}));
    EXPECT_EQ(j["units"], "");
    EXPECT_EQ(j["zero_samples"], 1);
    EXPECT_EQ(j["valid_samples"], 30 - 4 - 1);
    const auto& g = j["gaps"];
    EXPECT_EQ(g["count"], 3);
    EXPECT_EQ(g["markers_with_gaps"], 2);
    ASSERT_EQ(g["markers"].size(), 3u);
    EXPECT_EQ(g["markers"][0]["name"], "AAAA");
    EXPECT_EQ(g["markers"][0]["count"], 2);
    EXPECT_EQ(g["markers"][0]["longest"], 3);
    EXPECT_EQ(g["markers"][0]["ranges"], nlohmann::json({{22, 24}, {27, 27}}));
    EXPECT_EQ(g["markers"][1]["count"], 0);
    EXPECT_EQ(g["markers"][2]["ranges"], nlohmann::json({{29, 29}}));
    bool dup = false, units = false;
    for (const auto& w : j["warnings"]) {
        dup = dup || w.get<std::string>().find("repeats") != std::string::npos;
        units = units || w.get<std::string>().find("POINT:UNITS") != std::string::npos;
    }
    EXPECT_TRUE(dup);
    EXPECT_TRUE(units);
    const std::string text = inspect_text(j);
    EXPECT_NE(text.find("gaps       3 in 2 of 3 markers; longest 3 frames (AAAA)"), std::string::npos) << text;

    InspectOptions valid;
    valid.zeros = C3dReadOptions::ZeroSamples::Valid;
    const nlohmann::json v = inspect_file(dir / "take.c3d", valid);
    EXPECT_EQ(v["valid_samples"], 30 - 4);
    EXPECT_EQ(v["gaps"]["count"], 2);
}

TEST(InspectReport, JsonNeverFailsOnBytes) {
    std::string b = write_c3d_bytes(plain_take({"Cafe", "Nase"}, 2));
    const std::size_t pstart = (static_cast<unsigned char>(b[0]) - 1u) * 512u;
    b[b.find("Cafe", pstart) + 3] = static_cast<char>(0xe9);
    // A folder name that is not UTF-8 either (Latin-1 u umlaut).
    const auto dir = mofrag::test::temp_dir("inspect_bytes") / "M\xfcnd";
    std::filesystem::create_directories(dir);
    mofrag::test::write_file(dir / "take.c3d", b);
    const nlohmann::json j = inspect_file(dir / "take.c3d");
    std::string text;
    ASSERT_NO_THROW(text = j.dump());
    EXPECT_EQ(j["labels"][0], "Caf\xc3\xa9");
    EXPECT_NE(j["file"].get<std::string>().find("M\xc3\xbcnd"), std::string::npos);
    EXPECT_EQ(json_path("/tmp/\xe5\x8f\xa3.c3d"), "/tmp/\xe5\x8f\xa3.c3d");  // UTF-8 kept
}
