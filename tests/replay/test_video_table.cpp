// The reference video's frame-time table (TAKE.video.json): written by hand in the format the
// capture side writes, round trips, corrupt tables refused with one line, and the lookup of
// the video frame for a take frame.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "core/error.h"
#include "replay/json_file.h"
#include "replay/video_table.h"
#include "tests/support/test_support.h"

using namespace mofrag;
using namespace mofrag::replay;
namespace fs = std::filesystem;

namespace {

// A table as the capture side writes it: 30 fps video beside a 120 Hz take starting at frame
// 1, video frame i showing take frame 1 + 4i.
nlohmann::json example(int rows = 5) {
    nlohmann::json frames = nlohmann::json::array();
    for (int i = 0; i < rows; ++i) frames.push_back({i, i / 30.0, 1 + 4 * i});
    return {{"version", 1},
            {"video", "TAKE.mp4"},
            {"source", "/dev/video0"},
            {"format", "MJPEG 1280x720 @ 30 fps"},
            {"width", 1280},
            {"height", 720},
            {"fps_nominal", 30},
            {"frames_captured", rows + 2},
            {"frames_written", rows},
            {"frames_dropped", 2},
            {"mocap_rate_hz", 120},
            {"mocap_first_frame", 1},
            {"frames", frames}};
}

fs::path write(const fs::path& dir, const std::string& name, const std::string& text) {
    test::write_file(dir / name, text);
    return dir / name;
}

}  // namespace

TEST(VideoTable, ReadsTheCaptureSidesFormat) {
    const auto dir = test::temp_dir("vt");
    const std::string text =
        R"({"version":1, "video":"TAKE.mp4", "source": "/dev/video0", "format": "MJPEG 1280x720 @ 30 fps",)"
        R"( "width":1280, "height":720, "fps_nominal":30, "frames_captured":4, "frames_written":3,)"
        R"( "frames_dropped":1, "mocap_rate_hz":120, "mocap_first_frame":1,)"
        R"( "frames": [[0, 0.0, 1], [1, 0.0334, 5], [2, 0.1001, 13]]})";
    const VideoTable t = read_video_table(write(dir, "TAKE.video.json", text));
    EXPECT_EQ(t.table, dir / "TAKE.video.json");
    EXPECT_EQ(t.video, dir / "TAKE.mp4");  // relative to the table's folder
    EXPECT_EQ(t.source, "/dev/video0");
    EXPECT_EQ(t.format, "MJPEG 1280x720 @ 30 fps");
    EXPECT_EQ(t.width, 1280);
    EXPECT_EQ(t.height, 720);
    EXPECT_EQ(t.fps_nominal, 30);
    EXPECT_EQ(t.frames_captured, 4);
    EXPECT_EQ(t.frames_written, 3);
    EXPECT_EQ(t.frames_dropped, 1);
    EXPECT_EQ(t.mocap_rate_hz, 120);
    EXPECT_EQ(t.mocap_first_frame, 1);
    ASSERT_EQ(t.frames.size(), 3u);
    EXPECT_EQ(t.frames[1], (VideoFrameTime{1, 0.0334, 5}));
    EXPECT_EQ(t.frames[2], (VideoFrameTime{2, 0.1001, 13}));
}

TEST(VideoTable, RoundTrip) {
    const auto dir = test::temp_dir("vt");
    VideoTable t;
    t.video = dir / "take.avi";
    t.source = "/dev/video2";
    t.format = "YUYV 640x480 @ 60 fps";
    t.width = 640;
    t.height = 480;
    t.fps_nominal = 59.94;
    t.frames_captured = 1000;
    t.frames_written = 998;
    t.frames_dropped = 2;
    t.mocap_rate_hz = 100;
    t.mocap_first_frame = 37;
    for (int i = 0; i < 998; ++i) t.frames.push_back({i, 0.0167 * i + 0.001, 37 + (i * 100) / 60});
    write_video_table(dir / "take.video.json", t);
    // The video is written by name: the pair can be moved together.
    EXPECT_EQ(read_json_file(dir / "take.video.json")["video"], "take.avi");
    const VideoTable r = read_video_table(dir / "take.video.json");
    EXPECT_EQ(r.video, t.video);
    EXPECT_EQ(r.source, t.source);
    EXPECT_EQ(r.format, t.format);
    EXPECT_EQ(r.width, t.width);
    EXPECT_EQ(r.height, t.height);
    EXPECT_EQ(r.fps_nominal, t.fps_nominal);
    EXPECT_EQ(r.frames_captured, t.frames_captured);
    EXPECT_EQ(r.frames_written, t.frames_written);
    EXPECT_EQ(r.frames_dropped, t.frames_dropped);
    EXPECT_EQ(r.mocap_rate_hz, t.mocap_rate_hz);
    EXPECT_EQ(r.mocap_first_frame, t.mocap_first_frame);
    EXPECT_EQ(r.frames, t.frames);  // doubles survive exactly (shortest round-trip form)
}

TEST(VideoTable, PathBesideTheTake) {
    EXPECT_EQ(video_table_path_for("/a/b/TAKE.c3d"), fs::path("/a/b/TAKE.video.json"));
    EXPECT_EQ(video_table_path_for("take.trc"), fs::path("take.video.json"));
}

TEST(VideoTable, LookupIsTheLastVideoFrameAtOrBeforeTheTakeFrame) {
    VideoTable t;
    // Video frame i shows take frame 3 + 4i (the camera started two frames late); frames 8
    // and 9 show the same take frame.
    for (int i = 0; i < 8; ++i) t.frames.push_back({i, i / 30.0, 3 + 4 * i});
    t.frames.push_back({8, 8 / 30.0, 35});
    t.frames.push_back({9, 9 / 30.0, 35});
    EXPECT_EQ(t.video_frame_for(-5), 0);  // before the video: its first frame
    EXPECT_EQ(t.video_frame_for(1), 0);
    EXPECT_EQ(t.video_frame_for(3), 0);
    EXPECT_EQ(t.video_frame_for(6), 0);
    EXPECT_EQ(t.video_frame_for(7), 1);
    EXPECT_EQ(t.video_frame_for(26), 5);
    EXPECT_EQ(t.video_frame_for(27), 6);
    EXPECT_EQ(t.video_frame_for(30), 6);
    EXPECT_EQ(t.video_frame_for(31), 7);
    EXPECT_EQ(t.video_frame_for(34), 7);
    EXPECT_EQ(t.video_frame_for(35), 9);  // the last of the two
    EXPECT_EQ(t.video_frame_for(1000), 9);
    EXPECT_EQ(t.row_for_mocap_frame(7), 1);
    EXPECT_EQ(VideoTable{}.video_frame_for(1), -1);
}

TEST(VideoTable, CorruptTablesAreRefusedWithOneLine) {
    const auto dir = test::temp_dir("vt");
    struct Case {
        std::string name, expect;
        std::function<void(nlohmann::json&)> edit;
    };
    const std::vector<Case> cases = {
        {"missing video", "\"video\"", [](auto& j) { j.erase("video"); }},
        {"missing frames", "\"frames\"", [](auto& j) { j.erase("frames"); }},
        {"missing mocap rate", "\"mocap_rate_hz\"", [](auto& j) { j.erase("mocap_rate_hz"); }},
        {"missing first frame", "\"mocap_first_frame\"", [](auto& j) { j.erase("mocap_first_frame"); }},
        {"version 2", "version 2", [](auto& j) { j["version"] = 2; }},
        {"video not a string", "\"video\"", [](auto& j) { j["video"] = 7; }},
        {"empty video", "\"video\"", [](auto& j) { j["video"] = ""; }},
        {"width a string", "\"width\"", [](auto& j) { j["width"] = "1280"; }},
        {"zero height", "\"height\"", [](auto& j) { j["height"] = 0; }},
        {"huge width", "\"width\"", [](auto& j) { j["width"] = 100000; }},
        {"negative fps", "\"fps_nominal\"", [](auto& j) { j["fps_nominal"] = -30; }},
        {"fractional count", "\"frames_written\"", [](auto& j) { j["frames_written"] = 4.5; }},
        {"frames an object", "\"frames\"", [](auto& j) { j["frames"] = nlohmann::json::object(); }},
        {"no rows", "empty", [](auto& j) { j["frames"] = nlohmann::json::array(); }},
        {"short row", "frames[2]",
         [](auto& j) {
             j["frames"][2] = {2, 0.066};
         }},
        {"text in a row", "frames[1]", [](auto& j) { j["frames"][1][2] = "5"; }},
        {"fractional video frame", "frames[3]", [](auto& j) { j["frames"][3][0] = 3.5; }},
        {"video frames fall", "frames[3]", [](auto& j) { j["frames"][3][0] = 1; }},
        {"video frame repeats", "frames[2]", [](auto& j) { j["frames"][2][0] = 1; }},
        {"time falls", "frames[4]", [](auto& j) { j["frames"][4][1] = 0.01; }},
        {"mocap frame falls", "frames[2]", [](auto& j) { j["frames"][2][2] = 2; }},
        {"negative video frame", "frames[0]", [](auto& j) { j["frames"][0][0] = -1; }},
        {"beyond frames_written", "frames_written", [](auto& j) { j["frames_written"] = 3; }},
        {"not an object", "object",
         [](auto& j) {
             j = nlohmann::json::array({1, 2});
         }},
    };
    for (const Case& c : cases) {
        nlohmann::json j = example();
        c.edit(j);
        const fs::path p = write(dir, "bad.video.json", j.dump());
        try {
            read_video_table(p);
            ADD_FAILURE() << c.name << ": accepted";
        } catch (const FormatError& e) {
            const std::string what = e.what();
            EXPECT_NE(what.find(c.expect), std::string::npos) << c.name << ": " << what;
            EXPECT_NE(what.find("bad.video.json"), std::string::npos) << c.name << ": " << what;
            EXPECT_EQ(what.find('\n'), std::string::npos) << c.name << ": " << what;
        }
    }
    // Not JSON at all, cut short, and no file.
    EXPECT_THROW(read_video_table(write(dir, "text.video.json", "video: take.mp4\n")), FormatError);
    EXPECT_THROW(read_video_table(write(dir, "cut.video.json", example().dump().substr(0, 120))), FormatError);
    EXPECT_THROW(read_video_table(dir / "none.video.json"), IoError);
    EXPECT_THROW(read_video_table(dir), IoError);
    // Two frames at the same time (a coarse clock) are kept.
    nlohmann::json same = example();
    same["frames"][2][1] = same["frames"][1][1];
    EXPECT_EQ(read_video_table(write(dir, "same.video.json", same.dump())).frames.size(), 5u);
    // The unedited example reads.
    EXPECT_EQ(read_video_table(write(dir, "good.video.json", example().dump())).frames.size(), 5u);
}
