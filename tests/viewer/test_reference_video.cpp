// The reference video beside a take, end to end through the mofrag binary: `render
// --side-by-side-video` (the output decoded frame by frame) and the monitor's "Reference
// video" panel (screenshots under Xvfb). The videos are generated so that every frame shows
// its own index (coded_video.h); the expected frame at each instant comes from the table's
// formula, not from the code under test.
#include <signal.h>
#include <sys/wait.h>

#include <gtest/gtest.h>
#include <stb_image.h>

#include <algorithm>
#include <chrono>
#include <nlohmann/json.hpp>
#include <thread>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "capture/vicon_server.h"
#include "coded_video.h"
#include "display.h"
#include "image_checks.h"
#include "replay/c3d.h"
#include "replay/video_table.h"
#include "sim/face_rig.h"
#include "tests/support/test_support.h"

using namespace mofrag;
namespace fs = std::filesystem;

namespace {

constexpr double kRate = 120, kFps = 30;
constexpr int kTakeFrames = 240, kVideoFrames = 60;
// The camera started two take frames late: video frame i shows take frame first + 2 + 4i,
// where the take's frames are numbered from `first` (1 unless a test says otherwise). No
// video frame starts exactly at a rendered instant.
constexpr std::int64_t kOffset = 2;

// The video frame the table gives for take frame `f`: the last i with first + 2 + 4i ≤ f, else 0.
std::int64_t expected_video_frame(std::int64_t f, std::int64_t first = 1) {
    std::int64_t best = 0;
    for (std::int64_t i = 0; i < kVideoFrames; ++i)
        if (first + kOffset + 4 * i <= f) best = i;
    return best;
}

// The procedural face opening and closing its jaw, 2 s at 120 Hz, frames numbered from `first`.
Take face_take(std::int64_t first) {
    static const sim::FaceRig rig = sim::procedural_rig();
    Take t;
    t.layout = rig.layout;
    t.rate_hz = kRate;
    t.first_frame = first;
    for (int k = 0; k < kTakeFrames; ++k) {
        const double time = k / kRate;
        Positions P = sim::marker_positions(rig, {{"jawOpen", 0.5 + 0.5 * std::sin(2 * M_PI * time)}});
        Eigen::Isometry3d head = Eigen::Isometry3d::Identity();
        head.translation() = Eigen::Vector3d(0, 1500, 200);
        MarkerFrame f(t.layout.size());
        f.index = first + k;
        f.source_time_s = f.receive_time_s = time;
        for (int i = 0; i < P.rows(); ++i) f.set(i, head * Eigen::Vector3d(P.row(i).transpose()));
        t.frames.push_back(std::move(f));
    }
    return t;
}

// dir/take.c3d, dir/take.<ext> with `video_frames` coded frames, dir/take.video.json whose
// table lists kVideoFrames frames.
fs::path take_with_video(const std::string& tag, const std::string& ext = ".avi", int video_frames = kVideoFrames,
                         std::int64_t first = 1) {
    const fs::path dir = test::temp_dir(tag);
    replay::write_c3d(dir / "take.c3d", face_take(first));
    EXPECT_TRUE(test::write_coded_video(dir / ("take" + ext), video_frames, 320, 240, kFps));
    replay::write_video_table(dir / "take.video.json",
                              test::coded_table(dir / ("take" + ext), kVideoFrames, kFps, kRate, first, kOffset));
    return dir;
}

using test::load_png;

viewer::Image from_bgr(const cv::Mat& bgr) {
    viewer::Image im;
    im.width = bgr.cols;
    im.height = bgr.rows;
    im.rgb.resize(static_cast<size_t>(bgr.cols) * bgr.rows * 3);
    cv::Mat rgb(bgr.rows, bgr.cols, CV_8UC3, im.rgb.data());
    cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
    return im;
}

// Pixels of [x0, x1) × [y0, y1) that are not the renderer's background.
int non_background(const viewer::Image& im, int x0, int y0, int x1, int y1) {
    const auto bg = viewer::RenderOptions{}.background;
    int n = 0;
    for (int y = y0; y < y1; ++y)
        for (int x = x0; x < x1; ++x) {
            const auto* p = im.pixel(x, y);
            int d = 0;
            for (int k = 0; k < 3; ++k) d = std::max(d, std::abs(p[k] - static_cast<int>(std::lround(bg[k] * 255))));
            n += d > 40;
        }
    return n;
}

std::string bin() { return test::mofrag_binary().string(); }

int lines(const std::string& s) { return static_cast<int>(std::count(s.begin(), s.end(), '\n')); }

}  // namespace

TEST(ReferenceVideoRender, RightHalfIsTheTablesFrameLeftHalfTheFace) {
    MOFRAG_DISPLAY_OR_SKIP();
    const fs::path dir = take_with_video("refv_render");
    auto r = test::run_command(bin() + " render " + (dir / "take.c3d").string() + " --out " +
                               (dir / "out.mp4").string() + " --side-by-side-video --size 640x360 --fps 30 --json");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_EQ(fs::path(nlohmann::json::parse(r.out)["reference_video"].get<std::string>()), dir / "take.avi");
    cv::VideoCapture cap((dir / "out.mp4").string(), cv::CAP_FFMPEG);
    ASSERT_TRUE(cap.isOpened());
    std::vector<viewer::Image> frames;
    for (cv::Mat m; cap.read(m);) frames.push_back(from_bgr(m));
    ASSERT_EQ(frames.size(), 60u);  // 2 s at 30 fps
    if (const char* keep = std::getenv("MOFRAG_VIEWER_DUMP"))
        fs::copy_file(dir / "out.mp4", fs::path(keep) / "render_side_by_side_video.mp4",
                      fs::copy_options::overwrite_existing);
    ASSERT_EQ(frames[0].width, 640);
    ASSERT_EQ(frames[0].height, 360);
    for (int k : {0, 1, 2, 7, 30, 31, 59}) {
        const viewer::Image& im = frames[static_cast<size_t>(k)];
        // Output frame k shows take row 4k (120 Hz at 30 fps), take frame 1 + 4k.
        const std::int64_t want = expected_video_frame(1 + 4 * k);
        // 320 × 240 video letterboxed into the 320 × 360 right half: rows 60..300.
        EXPECT_EQ(test::read_code(im, 320, 60, 320, 240), want) << "output frame " << k;
        EXPECT_LT(test::grey_variance(im, 330, 0, 630, 50), 30.0) << "letterbox bar, frame " << k;
        EXPECT_GT(non_background(im, 0, 0, 320, 360), 2000) << "no face on the left, frame " << k;
    }
}

TEST(ReferenceVideoRender, PngSequenceWithATableNamedOnTheCommandLine) {
    MOFRAG_DISPLAY_OR_SKIP();
    const fs::path dir = take_with_video("refv_png", ".mp4");
    fs::rename(dir / "take.video.json", dir / "elsewhere.json");
    // 10 fps: output frame k shows take frame 1 + 12k, video frames 3 apart (skipped through).
    auto r =
        test::run_command(bin() + " render " + (dir / "take.c3d").string() + " --out " + (dir / "frames").string() +
                          "/ --side-by-side-video " + (dir / "elsewhere.json").string() + " --size 640x360 --fps 10");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    for (int k : {0, 1, 5, 12, 19}) {
        char name[32];
        std::snprintf(name, sizeof name, "frame_%06d.png", k + 1);
        const viewer::Image im = load_png(dir / "frames" / name);
        ASSERT_EQ(im.width, 640) << name;
        EXPECT_EQ(test::read_code(im, 320, 60, 320, 240), expected_video_frame(1 + 12 * k)) << name;
        EXPECT_GT(non_background(im, 0, 0, 320, 360), 2000) << name;
    }
}

TEST(ReferenceVideoRender, MissingTableOrVideoIsOneLineAndNothingWritten) {
    MOFRAG_DISPLAY_OR_SKIP();
    const fs::path dir = take_with_video("refv_bad");
    const std::string take = (dir / "take.c3d").string();
    auto run = [&](const std::string& extra) {
        return test::run_command(bin() + " render " + take + " --out " + (dir / "out.mp4").string() +
                                 " --size 320x240 " + extra);
    };
    // No such table.
    auto r = run("--side-by-side-video " + (dir / "none.json").string());
    EXPECT_EQ(r.exit_code, 1);
    EXPECT_EQ(lines(r.err), 1) << r.err;
    EXPECT_NE(r.err.find("none.json"), std::string::npos) << r.err;
    // No table beside the take.
    fs::rename(dir / "take.video.json", dir / "kept.json");
    r = run("--side-by-side-video");
    EXPECT_EQ(r.exit_code, 1);
    EXPECT_EQ(lines(r.err), 1) << r.err;
    EXPECT_NE(r.err.find("take.video.json"), std::string::npos) << r.err;
    // A corrupt table.
    test::write_file(dir / "take.video.json", R"({"version":1,"video":"take.avi"})");
    r = run("--side-by-side-video");
    EXPECT_EQ(r.exit_code, 1);
    EXPECT_EQ(lines(r.err), 1) << r.err;
    fs::rename(dir / "kept.json", dir / "take.video.json");
    // The video is gone.
    fs::rename(dir / "take.avi", dir / "moved.avi");
    r = run("--side-by-side-video");
    EXPECT_EQ(r.exit_code, 1);
    EXPECT_EQ(lines(r.err), 1) << r.err;
    EXPECT_NE(r.err.find("take.avi"), std::string::npos) << r.err;
    // The video holds half the frames its table lists.
    ASSERT_TRUE(test::write_coded_video(dir / "take.avi", kVideoFrames / 2, 320, 240, kFps));
    r = run("--side-by-side-video");
    EXPECT_EQ(r.exit_code, 1);
    EXPECT_EQ(lines(r.err), 1) << r.err;
    EXPECT_NE(r.err.find("cannot be decoded"), std::string::npos) << r.err;
    // With --side-by-side as well.
    r = run("--side-by-side-video --side-by-side " + take);
    EXPECT_EQ(r.exit_code, 2);
    EXPECT_FALSE(fs::exists(dir / "out.mp4"));
}

TEST(ReferenceVideoView, PanelShowsTheTablesFrameForTheShownTakeFrame) {
    MOFRAG_DISPLAY_OR_SKIP();
    const fs::path dir = take_with_video("refv_view");
    for (std::int64_t seek : {101, 2, 240, 7}) {
        const fs::path shot = dir / ("shot_" + std::to_string(seek) + ".png");
        auto r =
            test::run_command(bin() + " view " + (dir / "take.c3d").string() + " --seek-frame " + std::to_string(seek) +
                              " --start-paused --screenshot " + shot.string() + " --after-frames 5 --json");
        ASSERT_EQ(r.exit_code, 0) << r.err;
        EXPECT_EQ(r.err, "");
        const auto j = nlohmann::json::parse(r.out);
        ASSERT_TRUE(j.contains("reference_video")) << r.out;
        const auto& v = j["reference_video"];
        const std::int64_t want = expected_video_frame(seek);
        EXPECT_EQ(v["mocap_frame"].get<std::int64_t>(), seek);
        EXPECT_EQ(v["video_frame"].get<std::int64_t>(), want) << "seek " << seek;
        EXPECT_EQ(v["status"], "");
        // The panel's pixels in the screenshot show that frame.
        const viewer::Image im = load_png(shot);
        ASSERT_GT(im.width, 0);
        const auto& rect = v["image"];
        const int x = rect[0], y = rect[1], w = rect[2], h = rect[3];
        EXPECT_GT(w, 200) << v.dump();
        EXPECT_NEAR(static_cast<double>(h) / w, 0.75, 0.02) << v.dump();
        EXPECT_EQ(test::read_code(im, x, y, w, h), want) << "seek " << seek << ", " << v.dump();
        // The face is still drawn in the middle.
        EXPECT_GT(test::grey_variance(im, im.width * 2 / 5, im.height / 4, im.width * 3 / 5, im.height * 3 / 4), 30.0);
        if (const char* keep = std::getenv("MOFRAG_VIEWER_DUMP"))
            fs::copy_file(shot, fs::path(keep) / ("view_reference_video_" + std::to_string(seek) + ".png"),
                          fs::copy_options::overwrite_existing);
    }
}

TEST(ReferenceVideoView, TakeNumberedFromFrame37) {
    MOFRAG_DISPLAY_OR_SKIP();
    // The table speaks of take frame numbers as stored (37, 38, ...), not of rows.
    const fs::path dir = take_with_video("refv_first", ".avi", kVideoFrames, 37);
    const fs::path shot = dir / "shot.png";
    auto r = test::run_command(bin() + " view " + (dir / "take.c3d").string() +
                               " --seek-frame 137 --start-paused --screenshot " + shot.string() +
                               " --after-frames 5 --json");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const auto v = nlohmann::json::parse(r.out)["reference_video"];
    const std::int64_t want = expected_video_frame(137, 37);
    ASSERT_EQ(want, 24);
    EXPECT_EQ(v["mocap_frame"].get<std::int64_t>(), 137);
    const auto& rect = v["image"];
    EXPECT_EQ(test::read_code(load_png(shot), rect[0], rect[1], rect[2], rect[3]), want) << v.dump();
    // And the renderer: output frame k at 10 fps shows take frame 37 + 12k.
    r = test::run_command(bin() + " render " + (dir / "take.c3d").string() + " --out " + (dir / "frames").string() +
                          "/ --side-by-side-video --size 640x360 --fps 10");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    for (int k : {0, 3, 17}) {
        char name[32];
        std::snprintf(name, sizeof name, "frame_%06d.png", k + 1);
        EXPECT_EQ(test::read_code(load_png(dir / "frames" / name), 320, 60, 320, 240),
                  expected_video_frame(37 + 12 * k, 37))
            << name;
    }
}

TEST(ReferenceVideoView, NoVideoHidesThePanel) {
    MOFRAG_DISPLAY_OR_SKIP();
    const fs::path dir = take_with_video("refv_novideo");
    auto r =
        test::run_command(bin() + " view " + (dir / "take.c3d").string() + " --no-video --exit-after-frames 5 --json");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_FALSE(nlohmann::json::parse(r.out).contains("reference_video")) << r.out;
}

TEST(ReferenceVideoView, MissingOrShortVideoIsAStatusLineAndOneWarning) {
    MOFRAG_DISPLAY_OR_SKIP();
    const fs::path dir = take_with_video("refv_view_bad", ".avi", kVideoFrames / 2);
    const std::string take = (dir / "take.c3d").string();
    // The video holds frames 0..29 only: take frame 200 wants video frame 49.
    auto r = test::run_command(bin() + " view " + take + " --seek-frame 200 --start-paused --screenshot " +
                               (dir / "short.png").string() + " --after-frames 5 --json");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_EQ(lines(r.err), 1) << r.err;
    EXPECT_NE(r.err.find("cannot be decoded"), std::string::npos) << r.err;
    auto v = nlohmann::json::parse(r.out)["reference_video"];
    EXPECT_EQ(v["wanted_frame"].get<int>(), 49);
    EXPECT_NE(v["status"].get<std::string>().find("49"), std::string::npos) << v.dump();
    // No video file at all: the take still plays, the panel says why.
    fs::remove(dir / "take.avi");
    r = test::run_command(bin() + " view " + take + " --screenshot " + (dir / "gone.png").string() +
                          " --after-frames 20 --json");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_EQ(lines(r.err), 1) << r.err;
    EXPECT_NE(r.err.find("reference video"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("take.avi"), std::string::npos) << r.err;
    v = nlohmann::json::parse(r.out)["reference_video"];
    EXPECT_NE(v["status"].get<std::string>().find("take.avi"), std::string::npos) << v.dump();
    EXPECT_EQ(v["video_frame"].get<int>(), -1);
    const viewer::Image im = load_png(dir / "gone.png");
    ASSERT_GT(im.width, 0);
    EXPECT_GT(test::grey_variance(im, im.width * 2 / 5, im.height / 4, im.width * 3 / 5, im.height * 3 / 4), 30.0);
}

TEST(ReferenceVideoView, BadTables) {
    MOFRAG_DISPLAY_OR_SKIP();
    const fs::path dir = take_with_video("refv_table");
    const std::string take = (dir / "take.c3d").string();
    test::write_file(dir / "take.video.json", R"({"version":1,"video":"take.avi","frames":[]})");
    // Found beside the take: a warning, and the take plays without the panel.
    auto r = test::run_command(bin() + " view " + take + " --exit-after-frames 5 --json");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_EQ(lines(r.err), 1) << r.err;
    EXPECT_NE(r.err.find("reference video off"), std::string::npos) << r.err;
    EXPECT_FALSE(nlohmann::json::parse(r.out).contains("reference_video"));
    // Named on the command line: it must read.
    r = test::run_command(bin() + " view " + take + " --video-table " + (dir / "take.video.json").string() +
                          " --exit-after-frames 5");
    EXPECT_EQ(r.exit_code, 1);
    EXPECT_EQ(lines(r.err), 1) << r.err;
    EXPECT_NE(r.err.find("take.video.json"), std::string::npos) << r.err;
}

namespace {

// The row of `t` shown at take frame `f`, found by a plain scan (not the code under test):
// the last row whose mocap frame is at or before f, else the first.
std::int64_t shown_video_frame(const VideoTable& t, std::int64_t f) {
    std::int64_t best = t.frames.front().video_frame;
    for (const VideoFrameTime& r : t.frames)
        if (r.mocap_frame <= f) best = r.video_frame;
    return best;
}

}  // namespace

// The whole path: `record --video` takes a coded clip as its camera beside a served take and
// writes the video and its table; `view` and `render` of the recording show, for a take
// frame, the recorded video frame its table gives (what that file frame shows is read from
// the recorded file itself, since the recorder re-encodes and may skip source frames).
TEST(ReferenceVideoEndToEnd, WhatRecordWritesViewAndRenderShow) {
    MOFRAG_DISPLAY_OR_SKIP();
    const fs::path dir = test::temp_dir("refv_e2e");
    ASSERT_TRUE(test::write_coded_video(dir / "clip.avi", 120, 320, 240, kFps));
    capture::ServerOptions so;
    so.port = 0;
    so.loop = true;
    so.log = [](const std::string&) {};
    capture::ViconServer server(capture::take_script(face_take(1), "face"), so);
    server.start();
    auto r = test::run_command(bin() + " record --feed 127.0.0.1:" + std::to_string(server.port()) + " --out " +
                               (dir / "take.c3d").string() + " --seconds 2 --video " + (dir / "clip.avi").string());
    server.stop();
    ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
    const VideoTable table = replay::read_video_table(dir / "take.video.json");  // what record writes reads here
    ASSERT_GT(table.frames.size(), 20u);
    // What each frame of the recorded file shows.
    std::vector<int> code;
    {
        cv::VideoCapture cap(table.video.string(), cv::CAP_FFMPEG);
        ASSERT_TRUE(cap.isOpened()) << table.video;
        for (cv::Mat m; cap.read(m);) {
            const viewer::Image im = from_bgr(m);
            code.push_back(test::read_code(im, 0, 0, im.width, im.height));
        }
    }
    ASSERT_EQ(static_cast<std::int64_t>(code.size()), table.frames_written);
    const Take take = replay::read_c3d(dir / "take.c3d");
    ASSERT_GT(take.frame_count(), 120);
    const std::int64_t first = take.frames.front().index;

    // The monitor, paused on two take frames.
    for (std::int64_t f : {first + 30, first + take.frame_count() - 20}) {
        const fs::path shot = dir / ("shot_" + std::to_string(f) + ".png");
        r = test::run_command(bin() + " view " + (dir / "take.c3d").string() + " --seek-frame " + std::to_string(f) +
                              " --start-paused --screenshot " + shot.string() + " --after-frames 5 --json");
        ASSERT_EQ(r.exit_code, 0) << r.err;
        const auto v = nlohmann::json::parse(r.out)["reference_video"];
        const std::int64_t want = shown_video_frame(table, f);
        EXPECT_EQ(v["video_frame"].get<std::int64_t>(), want);
        const auto& rect = v["image"];
        const int shown = test::read_code(load_png(shot), rect[0], rect[1], rect[2], rect[3]);
        EXPECT_GE(shown, 0);
        EXPECT_EQ(shown, code[static_cast<size_t>(want)]) << "take frame " << f << ", file frame " << want;
    }
    // The renderer: output frame k shows take row ⌊k · rate / 30⌋.
    r = test::run_command(bin() + " render " + (dir / "take.c3d").string() + " --out " + (dir / "frames").string() +
                          "/ --side-by-side-video --size 640x360 --fps 30");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    for (int k : {0, 10, 40}) {
        char name[32];
        std::snprintf(name, sizeof name, "frame_%06d.png", k + 1);
        const std::int64_t row = static_cast<std::int64_t>(std::floor(k * take.rate_hz / 30 + 1e-9));
        const std::int64_t want = shown_video_frame(table, first + row);
        EXPECT_EQ(test::read_code(load_png(dir / "frames" / name), 320, 60, 320, 240), code[static_cast<size_t>(want)])
            << name << ": take frame " << first + row << ", file frame " << want;
    }
}

namespace {

// `mofrag serve TAKE --port 0 --loop` in the background; the port it bound.
struct Serve {
    pid_t pid = -1;
    int port = 0;
    explicit Serve(const fs::path& take) {
        const auto log = test::temp_dir("refv_serve") / "serve.log";
        const auto r = test::run_command(bin() + " serve " + take.string() + " --port 0 --loop > " + log.string() +
                                         " 2>&1 & echo $!");
        pid = std::stoi(r.out);
        for (int i = 0; i < 200 && port == 0; ++i) {
            const std::string text = test::read_file(log);
            const auto at = text.find("127.0.0.1:");
            if (at != std::string::npos) port = std::atoi(text.c_str() + at + 10);
            if (port == 0) std::this_thread::sleep_for(std::chrono::milliseconds(50));
        }
    }
    ~Serve() {
        if (pid > 0) {
            kill(pid, SIGTERM);
            waitpid(pid, nullptr, 0);
        }
    }
    std::string feed() const { return "127.0.0.1:" + std::to_string(port); }
};

}  // namespace

// `view --feed … --video CLIP`: a clip made by ffmpeg is the camera while the monitor's record
// button records a served feed. Beside the recording: its video and table. Every row maps its
// video frame to the mocap frame of its time on the recording's timeline (first frame + time ×
// rate, within one frame), the rows span the recording, and ffprobe finds as many frames in
// the MP4 as the table has rows.
TEST(ReferenceVideoEndToEnd, MonitorRecordingOfAFeedRecordsTheVideoBesideIt) {
    MOFRAG_DISPLAY_OR_SKIP();
    const fs::path dir = test::temp_dir("refv_view_feed");
    replay::write_c3d(dir / "served.c3d", face_take(1));
    const auto ff = test::run_command("ffmpeg -nostdin -loglevel error -y -f lavfi -i testsrc=size=320x240:rate=30 -t 20 "
                                      "-pix_fmt yuv420p " + (dir / "clip.mp4").string());
    ASSERT_EQ(ff.exit_code, 0) << ff.err;
    Serve server(dir / "served.c3d");
    ASSERT_GT(server.port, 0);
    const auto r = test::run_command(bin() + " view --feed " + server.feed() + " --video " + (dir / "clip.mp4").string() +
                                     " --record " + (dir / "rec.c3d").string() +
                                     " --record-after-frames 10 --exit-after-frames 150 --json");
    ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
    const auto j = nlohmann::json::parse(r.out);
    ASSERT_EQ(j["videos"].size(), 1u) << r.out;
    const auto& jv = j["videos"][0];
    EXPECT_EQ(jv["take"], (dir / "rec.c3d").string());
    EXPECT_EQ(jv["file"], (dir / "rec.mp4").string());
    EXPECT_EQ(jv["error"], "");
    EXPECT_EQ(r.err.find("video"), std::string::npos) << r.err;

    const Take rec = replay::read_c3d(dir / "rec.c3d");
    ASSERT_GT(rec.frame_count(), 30);
    const VideoTable table = replay::read_video_table(dir / "rec.video.json");
    EXPECT_EQ(table.video, dir / "rec.mp4");
    EXPECT_EQ(table.mocap_first_frame, rec.first_frame);
    EXPECT_EQ(table.mocap_rate_hz, rec.rate_hz);
    EXPECT_EQ(table.width, 320);
    ASSERT_EQ(static_cast<std::int64_t>(table.frames.size()), table.frames_written);
    EXPECT_EQ(jv["frames_written"], table.frames_written);
    const double duration = static_cast<double>(rec.frame_count()) / rec.rate_hz;
    // About 30 video frames a second of the recording.
    EXPECT_NEAR(static_cast<double>(table.frames_written), duration * 30, duration * 30 / 4 + 3);
    const std::int64_t last = rec.first_frame + rec.frame_count() - 1;
    for (const auto& row : table.frames) {
        const double at = static_cast<double>(rec.first_frame) + row.time_s * rec.rate_hz;
        const double nearest = std::clamp(at, static_cast<double>(rec.first_frame), static_cast<double>(last));
        EXPECT_LE(std::abs(static_cast<double>(row.mocap_frame) - nearest), 1.0)
            << "video frame " << row.video_frame << " at " << row.time_s << " s";
    }
    // The video starts with the recording's first frame and ends with its last.
    EXPECT_GE(table.frames.front().time_s, -0.1);
    EXPECT_LE(table.frames.front().time_s, 0.1);
    EXPECT_LE(table.frames.back().time_s, duration + 0.1);
    EXPECT_GE(table.frames.back().time_s, duration - 0.2);
    const auto probe = test::run_command("ffprobe -v error -count_frames -select_streams v:0 -show_entries "
                                         "stream=nb_read_frames -of csv=p=0 " + (dir / "rec.mp4").string());
    ASSERT_EQ(probe.exit_code, 0) << probe.err;
    EXPECT_EQ(std::stoll(probe.out), table.frames_written);
}

// A video that does not open is one line before any window or connection, and nothing is
// written; --video without --feed is a usage error.
TEST(ReferenceVideoEndToEnd, MonitorVideoThatDoesNotOpenIsOneLineAndNothingWritten) {
    const fs::path dir = test::temp_dir("refv_view_feed_bad");
    for (const std::string& spec : {(dir / "missing.mp4").string(), std::string("/dev/video99")}) {
        const auto r = test::run_command(bin() + " view --feed 127.0.0.1:9 --video " + spec + " --record " +
                                         (dir / "rec.c3d").string());
        EXPECT_EQ(r.exit_code, 1) << r.err;
        EXPECT_EQ(lines(r.err), 1) << r.err;
        EXPECT_EQ(r.err.rfind("mofrag: " + spec + ": ", 0), 0u) << r.err;
        EXPECT_TRUE(fs::is_empty(dir)) << spec;
    }
    const auto t = test::run_command(bin() + " view " + (dir / "take.c3d").string() + " --video " + (dir / "clip.mp4").string());
    EXPECT_EQ(t.exit_code, 2) << t.err;
    EXPECT_NE(t.err.find("--video needs --feed"), std::string::npos) << t.err;
}

// The camera live in the monitor: a coded clip (every frame shows its index) played as the
// camera beside a feed served by `mofrag serve`. The screenshot, taken while the record button
// is on (so the frames come through the recorder), shows in the panel's image the very frame
// the panel says it shows; the recording still gets its video and table.
TEST(ReferenceVideoEndToEnd, MonitorShowsTheCameraLiveWhileItRecords) {
    MOFRAG_DISPLAY_OR_SKIP();
    const fs::path dir = test::temp_dir("refv_view_live");
    replay::write_c3d(dir / "served.c3d", face_take(1));
    ASSERT_TRUE(test::write_coded_video(dir / "clip.avi", 900, 320, 240, kFps));
    Serve server(dir / "served.c3d");
    ASSERT_GT(server.port, 0);
    const fs::path shot = dir / "live.png";
    const auto r = test::run_command(bin() + " view --feed " + server.feed() + " --video " + (dir / "clip.avi").string() +
                                     " --record " + (dir / "rec.c3d").string() + " --record-after-frames 10 --screenshot " +
                                     shot.string() + " --after-frames 90 --json");
    ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
    const auto j = nlohmann::json::parse(r.out);
    const auto& v = j["reference_video"];
    EXPECT_EQ(v["live"], (dir / "clip.avi").string());
    EXPECT_EQ(v["status"], "");
    const std::int64_t shown = v["video_frame"].get<std::int64_t>();
    EXPECT_GT(shown, 0);
    EXPECT_GT(v["frames_shown"].get<std::int64_t>(), 30);
    const auto& rect = v["image"];
    EXPECT_GT(rect[2].get<int>(), 100);
    EXPECT_EQ(test::read_code(load_png(shot), rect[0], rect[1], rect[2], rect[3]), shown);
    // The recording went on under the live view.
    ASSERT_EQ(j["videos"].size(), 1u) << r.out;
    const VideoTable table = replay::read_video_table(dir / "rec.video.json");
    EXPECT_GT(table.frames_written, 10);
    const auto probe = test::run_command("ffprobe -v error -count_frames -select_streams v:0 -show_entries "
                                         "stream=nb_read_frames -of csv=p=0 " + (dir / "rec.mp4").string());
    ASSERT_EQ(probe.exit_code, 0) << probe.err;
    EXPECT_EQ(std::stoll(probe.out), table.frames_written);
}
