// Frame numbers and --frames ranges through the mofrag binary. A take's frame numbers are the
// ones its file stores: a C3D written with first frame 101 numbers its rows 101, 102, ….
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "replay/c3d.h"
#include "replay/frame_range.h"
#include "replay/trc.h"
#include "tests/support/test_support.h"

using namespace mofrag;
namespace fs = std::filesystem;

namespace {

std::string quoted(const fs::path& p) { return "'" + p.string() + "'"; }

test::CommandResult mofrag_run(const std::string& args) {
    return test::run_command(quoted(test::mofrag_binary()) + " " + args);
}

// Marker i of frame number n sits at (n, 10 i, 0.5 n) mm, so every row names its frame.
Eigen::Vector3d position(std::int64_t n, int i) {
    return {static_cast<double>(n), 10.0 * i, 0.5 * static_cast<double>(n)};
}

// 30 frames numbered 101..130 at 100 Hz, 3 markers; marker 1 is hidden in frames 106..108.
fs::path numbered_take(const fs::path& dir) {
    Take t;
    t.layout = MarkerLayout::from_names({"a", "b", "c"});
    t.rate_hz = 100;
    t.first_frame = 101;
    for (std::int64_t n = 101; n <= 130; ++n) {
        MarkerFrame f(3);
        f.index = n;
        f.source_time_s = static_cast<double>(n - 1) / t.rate_hz;
        for (int i = 0; i < 3; ++i)
            if (!(i == 1 && n >= 106 && n <= 108)) f.set(i, position(n, i));
        t.frames.push_back(f);
    }
    const fs::path p = dir / "take.c3d";
    replay::write_c3d(p, t);
    return p;
}

}  // namespace

TEST(CliFrames, InspectShowsTheFramesAsTheFileNumbersThem) {
    if (!fs::exists(test::mofrag_binary())) GTEST_SKIP() << "mofrag binary not built";
    const fs::path take = numbered_take(test::temp_dir("frames_inspect"));
    const auto r = mofrag_run("inspect --json " + quoted(take));
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const auto j = nlohmann::json::parse(r.out);
    EXPECT_EQ(j["first_frame"], 101);
    EXPECT_EQ(j["header_first_frame"], 101);
    ASSERT_EQ(j["gaps"]["markers"][1]["ranges"].size(), 1u) << j["gaps"].dump();
    EXPECT_EQ(j["gaps"]["markers"][1]["ranges"][0], nlohmann::json({106, 108}));
    const auto text = mofrag_run("inspect " + quoted(take));
    EXPECT_NE(text.out.find("30 frames from frame 101"), std::string::npos) << text.out;
}

TEST(CliFrames, ConvertWritesExactlyTheFramesOfTheRangeWithTheirNumbers) {
    if (!fs::exists(test::mofrag_binary())) GTEST_SKIP() << "mofrag binary not built";
    const fs::path dir = test::temp_dir("frames_convert");
    const fs::path take = numbered_take(dir);
    for (const std::string ext : {".c3d", ".trc"}) {
        const fs::path out = dir / ("cut" + ext);
        const auto r = mofrag_run("convert --frames 110:119 --json " + quoted(take) + " " + quoted(out));
        ASSERT_EQ(r.exit_code, 0) << r.err;
        EXPECT_EQ(nlohmann::json::parse(r.out)["frame_count"], 10);
        const Take t = ext == ".c3d" ? replay::read_c3d(out) : replay::read_trc(out);
        EXPECT_EQ(t.first_frame, 110) << ext;
        ASSERT_EQ(t.frame_count(), 10) << ext;
        for (std::int64_t k = 0; k < 10; ++k) {
            const MarkerFrame& f = t.frames[static_cast<size_t>(k)];
            EXPECT_EQ(f.index, 110 + k) << ext;
            for (int i = 0; i < 3; ++i)
                EXPECT_LT((f.P.row(i).transpose() - position(110 + k, i)).norm(), 1e-3) << ext << " frame " << 110 + k;
        }
    }
    // Open ends run to the take's first and last frames.
    const fs::path tail = dir / "tail.c3d", head = dir / "head.c3d";
    ASSERT_EQ(mofrag_run("convert --frames 125: " + quoted(take) + " " + quoted(tail)).exit_code, 0);
    ASSERT_EQ(mofrag_run("convert --frames :103 " + quoted(take) + " " + quoted(head)).exit_code, 0);
    const Take t = replay::read_c3d(tail), h = replay::read_c3d(head);
    EXPECT_EQ(t.first_frame, 125);
    EXPECT_EQ(t.frame_count(), 6);
    EXPECT_EQ(h.first_frame, 101);
    EXPECT_EQ(h.frame_count(), 3);
}

TEST(CliFrames, BadOrOutOfRangeFramesAreOneLineUsageErrors) {
    if (!fs::exists(test::mofrag_binary())) GTEST_SKIP() << "mofrag binary not built";
    const fs::path dir = test::temp_dir("frames_bad");
    const fs::path take = numbered_take(dir);
    const std::pair<const char*, const char*> cases[] = {
        {"119:110", "is empty"},      {"abc", "is not a frame range"},  {"1:2:3", "is not a frame range"},
        {":", "is not a frame range"}, {"-5:3", "is not a frame range"}, {"90:95", "outside the take (frames 101..130)"},
        {"120:140", "--frames 140 is outside the take (frames 101..130)"}};
    for (const auto& [range, why] : cases) {
        const auto r = mofrag_run("convert --frames '" + std::string(range) + "' " + quoted(take) + " " +
                                  quoted(dir / "out.c3d"));
        EXPECT_EQ(r.exit_code, 2) << range << ": " << r.err;
        EXPECT_EQ(r.err.rfind("mofrag: ", 0), 0u) << r.err;
        EXPECT_NE(r.err.find("--frames"), std::string::npos) << r.err;
        EXPECT_NE(r.err.find(why), std::string::npos) << range << ": " << r.err;
        EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
        EXPECT_FALSE(fs::exists(dir / "out.c3d")) << range;
    }
}

TEST(FrameRange, CutTakeShiftsPhonesEventsAndAudioWithTheFrames) {
    Take t;
    t.layout = MarkerLayout::from_names({"a"});
    t.rate_hz = 100;
    t.first_frame = 1;
    for (int k = 0; k < 100; ++k) {
        MarkerFrame f(1);
        f.index = 1 + k;
        t.frames.push_back(f);
    }
    t.phones = {{"a", 0.0, 0.2}, {"b", 0.2, 0.45}, {"c", 0.45, 0.9}};
    t.events = {{"e1", "", "", 0.1}, {"e2", "", "", 0.3}};
    t.audio = Audio{1000, 1, std::vector<float>(1000)};
    for (size_t s = 0; s < 1000; ++s) t.audio->samples[s] = static_cast<float>(s);
    // Frames 21..50: rows 20..49, 0.2 s .. 0.5 s.
    const Take c = replay::cut_take(t, replay::parse_frame_range("21:50"));
    EXPECT_EQ(c.first_frame, 21);
    ASSERT_EQ(c.frame_count(), 30);
    EXPECT_EQ(c.frames.front().index, 21);
    ASSERT_EQ(c.phones.size(), 2u);
    EXPECT_EQ(c.phones[0].label, "b");
    EXPECT_NEAR(c.phones[0].start_s, 0.0, 1e-12);
    EXPECT_NEAR(c.phones[0].end_s, 0.25, 1e-12);
    EXPECT_EQ(c.phones[1].label, "c");
    EXPECT_NEAR(c.phones[1].end_s, 0.3, 1e-12);  // clipped at the cut's end
    ASSERT_EQ(c.events.size(), 1u);
    EXPECT_EQ(c.events[0].label, "e2");
    EXPECT_NEAR(c.events[0].time_s, 0.1, 1e-12);
    ASSERT_EQ(c.audio->samples.size(), 300u);
    EXPECT_EQ(c.audio->samples.front(), 200.0f);
}
