// `mofrag inspect` and `mofrag convert` run as a user would run them; expected values come
// from the sample suite's README and from decoding the file's bytes here.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "tests/support/test_support.h"

namespace {

std::string slurp(const std::filesystem::path& p) { return mofrag::test::read_file(p); }


std::string quoted(const std::filesystem::path& p) { return "'" + p.string() + "'"; }

mofrag::test::CommandResult mofrag_run(const std::string& args) {
    const auto bin = mofrag::test::mofrag_binary();
    EXPECT_TRUE(std::filesystem::exists(bin)) << "build the mofrag target first: " << bin;
    return mofrag::test::run_command(quoted(bin) + " " + args);
}

}  // namespace

TEST(CliInspect, JsonKeysAndValuesForFacialCapture) {
    MOFRAG_SHARED_DATA_OR_SKIP(p, "c3d/sample_29__Facial-Sing.c3d");
    const auto r = mofrag_run("inspect --json " + quoted(p));
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const auto j = nlohmann::json::parse(r.out);
    for (const char* key : {"format", "point_count", "point_rate", "frame_count", "first_frame", "units", "labels",
                            "analog_count", "analog_rate", "event_count", "valid_samples", "mean_xyz"})
        EXPECT_TRUE(j.contains(key)) << key;
    // README: 38 points x 3000 frames at 100 Hz, no analog, no events.
    EXPECT_EQ(j["format"], "c3d");
    EXPECT_EQ(j["point_count"], 38);
    EXPECT_EQ(j["frame_count"], 3000);
    EXPECT_DOUBLE_EQ(j["point_rate"].get<double>(), 100.0);
    EXPECT_EQ(j["analog_count"], 0);
    EXPECT_EQ(j["event_count"], 0);
    EXPECT_EQ(j["labels"].size(), 38u);
    EXPECT_EQ(j["labels"][0], "root-1");

    // valid_samples and mean_xyz from the raw bytes: Intel float, 4 words per point.
    const std::string b = slurp(p);
    auto u16 = [&](std::size_t at) { return static_cast<unsigned>(static_cast<unsigned char>(b[at]) | (static_cast<unsigned char>(b[at + 1]) << 8)); };
    auto f32 = [&](std::size_t at) {
        float f;
        std::memcpy(&f, b.data() + at, 4);
        return f;
    };
    EXPECT_EQ(j["first_frame"], u16(6));
    const std::size_t data = (u16(16) - 1) * 512u, points = u16(2), frames = u16(8) - u16(6) + 1;
    std::int64_t valid = 0;
    double sx = 0, sy = 0, sz = 0;
    for (std::size_t f = 0; f < frames; ++f)
        for (std::size_t i = 0; i < points; ++i) {
            const std::size_t at = data + (f * points + i) * 16;
            const float x = f32(at), y = f32(at + 4), z = f32(at + 8), w = f32(at + 12);
            const int word = w >= 0 && w < 65536 ? static_cast<std::int16_t>(static_cast<std::uint16_t>(w)) : -1;
            if (word < 0 || !std::isfinite(x) || !std::isfinite(y) || !std::isfinite(z)) continue;
            ++valid, sx += x, sy += y, sz += z;
        }
    EXPECT_EQ(j["valid_samples"], valid);
    ASSERT_TRUE(j["mean_xyz"].is_array());
    EXPECT_NEAR(j["mean_xyz"][0].get<double>(), sx / valid, 1e-6);
    EXPECT_NEAR(j["mean_xyz"][1].get<double>(), sy / valid, 1e-6);
    EXPECT_NEAR(j["mean_xyz"][2].get<double>(), sz / valid, 1e-6);
}

TEST(CliInspect, JsonForIntegerFileWithAnalogAndEvents) {
    MOFRAG_SHARED_DATA_OR_SKIP(p, "c3d/sample_01__Eb015si.c3d");
    const auto r = mofrag_run("inspect --json " + quoted(p));
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const auto j = nlohmann::json::parse(r.out);
    // README: 26 x 450 @ 50 Hz, 16 analog channels @ 200 Hz, 3 header events, MIPS.
    EXPECT_EQ(j["point_count"], 26);
    EXPECT_EQ(j["frame_count"], 450);
    EXPECT_DOUBLE_EQ(j["point_rate"].get<double>(), 50.0);
    EXPECT_EQ(j["analog_count"], 16);
    EXPECT_DOUBLE_EQ(j["analog_rate"].get<double>(), 200.0);
    EXPECT_EQ(j["event_count"], 3);
    EXPECT_EQ(j["units"], "mm");
    EXPECT_EQ(j["labels"].size(), 26u);  // POINT:LABELS has 48 entries, only 26 are stored points
    EXPECT_EQ(j["processor"], "MIPS");
    EXPECT_EQ(j["storage"], "integer");
}

TEST(CliInspect, HumanReadableAndUnreadableFile) {
    MOFRAG_SHARED_DATA_OR_SKIP(p, "c3d/sample_29__Facial-Sing.c3d");
    const auto r = mofrag_run("inspect " + quoted(p));
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_NE(r.out.find("38"), std::string::npos);
    EXPECT_NE(r.out.find("3000 frames"), std::string::npos);

    const auto dir = mofrag::test::temp_dir("inspect");
    {
        std::ofstream(dir / "bad.c3d", std::ios::binary) << "this is not a c3d file";
    }
    const auto bad = mofrag_run("inspect --json " + quoted(dir / "bad.c3d"));
    EXPECT_EQ(bad.exit_code, 1);
    EXPECT_NE(bad.err.find("bad.c3d"), std::string::npos);
    EXPECT_EQ(std::count(bad.err.begin(), bad.err.end(), '\n'), 1) << bad.err;
    const auto missing = mofrag_run("inspect " + quoted(dir / "missing.c3d"));
    EXPECT_EQ(missing.exit_code, 1);
    EXPECT_NE(missing.err.find("missing.c3d"), std::string::npos);
    EXPECT_EQ(mofrag_run("inspect").exit_code, 2);
}

TEST(CliConvert, C3dToC3dKeepsSummary) {
    MOFRAG_SHARED_DATA_OR_SKIP(p, "c3d/sample_02__dec_int.c3d");
    const auto dir = mofrag::test::temp_dir("convert");
    const auto out = dir / "norm.c3d";
    const auto c = mofrag_run("convert " + quoted(p) + " " + quoted(out));
    ASSERT_EQ(c.exit_code, 0) << c.err;
    const auto a = nlohmann::json::parse(mofrag_run("inspect --json " + quoted(p)).out);
    const auto b = nlohmann::json::parse(mofrag_run("inspect --json " + quoted(out)).out);
    for (const char* key : {"point_count", "frame_count", "point_rate", "first_frame", "units", "labels", "analog_count",
                            "analog_rate", "event_count", "valid_samples"})
        EXPECT_EQ(a[key], b[key]) << key;
    EXPECT_EQ(b["processor"], "Intel");
    EXPECT_EQ(b["storage"], "float");
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(a["mean_xyz"][k].get<double>(), b["mean_xyz"][k].get<double>(), 1e-3);
}

TEST(CliInspect, ZerosOptionAndGapsSummary) {
    MOFRAG_SHARED_DATA_OR_SKIP(p, "c3d/sample_29__Facial-Sing.c3d");
    const auto occluded = nlohmann::json::parse(mofrag_run("inspect --json " + quoted(p)).out);
    const auto valid = nlohmann::json::parse(mofrag_run("inspect --json --zeros valid " + quoted(p)).out);
    // Samples at the origin move from occluded to valid and nothing else changes.
    EXPECT_EQ(occluded["zero_samples"], valid["zero_samples"]);
    EXPECT_EQ(valid["valid_samples"].get<std::int64_t>() - occluded["valid_samples"].get<std::int64_t>(),
              occluded["zero_samples"].get<std::int64_t>());
    ASSERT_TRUE(occluded["gaps"]["markers"].is_array());
    EXPECT_EQ(occluded["gaps"]["markers"].size(), 38u);
    // Every gap frame is a sample that is not valid: the ranges add up to the missing samples.
    std::int64_t gap_frames = 0;
    for (const auto& m : occluded["gaps"]["markers"])
        for (const auto& r : m["ranges"]) gap_frames += r[1].get<std::int64_t>() - r[0].get<std::int64_t>() + 1;
    EXPECT_EQ(gap_frames, 38 * 3000 - occluded["valid_samples"].get<std::int64_t>());
    EXPECT_EQ(mofrag_run("inspect --zeros maybe " + quoted(p)).exit_code, 2);
    const auto text = mofrag_run("inspect " + quoted(p));
    EXPECT_NE(text.out.find("  gaps "), std::string::npos) << text.out;
}

TEST(CliConvert, AFileThatCannotBeReadIsOneLineWithoutTheWarningsBeforeIt) {
    MOFRAG_SHARED_DATA_OR_SKIP(p, "c3d/sample_02__dec_int.c3d");
    const auto dir = mofrag::test::temp_dir("convert_cut");
    // Cut inside the parameter section (blocks 2-12; the data starts at block 13): the reader
    // notes the short parameter section, then cannot find the data.
    const std::string bytes = slurp(p);
    ASSERT_GT(bytes.size(), 1500u);
    {
        std::ofstream out(dir / "cut.c3d", std::ios::binary);
        out.write(bytes.data(), 1500);
    }
    for (const std::string& cmd : {"convert " + quoted(dir / "cut.c3d") + " " + quoted(dir / "cut.trc"),
                                  "inspect " + quoted(dir / "cut.c3d")}) {
        const auto r = mofrag_run(cmd);
        EXPECT_EQ(r.exit_code, 1) << cmd << ": " << r.err;
        EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << cmd << ": " << r.err;
        EXPECT_EQ(r.err.rfind("mofrag: " + (dir / "cut.c3d").string() + ": ", 0), 0u) << r.err;
        EXPECT_EQ(r.err.find("warning"), std::string::npos) << r.err;
    }
    // A file that reads, with a remark, still prints the remark.
    const auto ok = mofrag_run("convert " + quoted(p) + " " + quoted(dir / "whole.trc"));
    EXPECT_EQ(ok.exit_code, 0) << ok.err;
}
