// Reference video: a clip made by ffmpeg played as a camera, recorded beside a take served
// over real TCP; the frame-time table checked against the receive times in the raw session
// log and the MP4 against ffprobe; the recorder with an encoder that falls behind; the error
// lines of missing and wrong devices and unreadable files; the table's reader.
#include <signal.h>
#include <sys/wait.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <atomic>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <thread>

#include "capture/feed_record.h"
#include "capture/session_log.h"
#include "capture/vicon_frames.h"
#include "capture/vicon_wire.h"
#include "core/clock.h"
#include "core/error.h"
#include "hardware/hid.h"
#include "hardware/reference_video.h"
#include "hardware/video.h"
#include "replay/c3d.h"
#include "replay/json_file.h"
#include "replay/video_table.h"
#include "tests/support/test_support.h"

using namespace mofrag;
using namespace mofrag::hardware;
namespace fs = std::filesystem;

namespace {

// A test-pattern clip: `seconds` at `fps`, 320×240, H.264 in MP4.
fs::path make_clip(const std::string& tag, double seconds, int fps) {
    const auto path = test::temp_dir(tag) / "clip.mp4";
    const auto r = test::run_command("ffmpeg -nostdin -loglevel error -y -f lavfi -i testsrc=size=320x240:rate=" +
                                     std::to_string(fps) + " -t " + std::to_string(seconds) +
                                     " -pix_fmt yuv420p " + path.string());
    EXPECT_EQ(r.exit_code, 0) << r.err;
    return path;
}

// Frames in a video file as ffprobe decodes them, and its duration (s).
std::pair<std::int64_t, double> probe(const fs::path& video) {
    const auto r = test::run_command("ffprobe -v error -count_frames -select_streams v:0 -show_entries "
                                     "stream=nb_read_frames:format=duration -of json " + video.string());
    EXPECT_EQ(r.exit_code, 0) << r.err;
    const auto j = nlohmann::json::parse(r.out);
    return {std::stoll(j["streams"][0]["nb_read_frames"].get<std::string>()), std::stod(j["format"]["duration"].get<std::string>())};
}

using Server = test::ServedTake;

// The built-in actor speaking one sentence at 60 Hz (about 4.7 s).
fs::path actor_take() {
    static const fs::path take = [] {
        const auto dir = test::temp_dir("video_actor");
        test::write_file(dir / "text.txt", "the quick brown fox jumps over the lazy dog by the river bank today\n");
        const auto r = test::run_command(test::mofrag_binary().string() + " simulate --out " + (dir / "actor").string() +
                                         " --text " + (dir / "text.txt").string() + " --seed 7 --rate 60");
        EXPECT_EQ(r.exit_code, 0) << r.err;
        return dir / "actor" / "take_001.c3d";
    }();
    return take;
}

int lines(const std::string& s) { return static_cast<int>(std::count(s.begin(), s.end(), '\n')); }

// Every row of `table` against the receive times of the take's frames in the raw session log
// `mfl`, on the same clock: the row's mocap frame must be the one received nearest its time,
// within one frame (plus, where the machine held up the feed, the lateness of the receive
// times around it).
void expect_rows_at_the_mocap_frame_received_then(const VideoTable& table, const Take& c3d, const fs::path& mfl) {
    // Receive time of every mocap frame of the take, from the raw log.
    const auto log = capture::read_session_log(mfl);
    std::int64_t malformed = 0;
    std::map<std::int64_t, double> received;
    capture::wire::ServerPacket p;
    capture::FrameAssembler assembler;  // frame numbers as the SDK and the C3D count them
    MarkerFrame f;
    for (const auto& tp : capture::session_frame_packets(log, &malformed)) {
        ASSERT_TRUE(capture::wire::decode_server_packet(tp.bytes.data(), tp.bytes.size(), p).ok());
        ASSERT_TRUE(assembler.assemble(p, tp.time_s, f));
        if (f.index >= c3d.first_frame && f.index < c3d.first_frame + c3d.frame_count())
            received.emplace(f.index, f.receive_time_s);
    }
    EXPECT_EQ(malformed, 0);
    ASSERT_EQ(static_cast<std::int64_t>(received.size()), c3d.frame_count());
    // The take's timeline on the clock: the first frame's time is its receive time less the
    // least delay of the first second's frames (receive times are late, never early).
    const double period = 1 / c3d.rate_hz;
    double t0 = received.at(c3d.first_frame);
    for (const auto& [id, rt] : received)
        if (static_cast<double>(id - c3d.first_frame) * period < 1.0)
            t0 = std::min(t0, rt - static_cast<double>(id - c3d.first_frame) * period);
    const std::int64_t last = c3d.first_frame + c3d.frame_count() - 1;
    auto late = [&](std::int64_t id) { return received.at(id) - (t0 + static_cast<double>(id - c3d.first_frame) * period); };
    int strict = 0;
    for (const auto& row : table.frames) {
        EXPECT_GE(row.time_s, 0) << "video frame " << row.video_frame << " before the take's first frame";
        const double t = t0 + row.time_s;
        std::int64_t nearest = received.begin()->first;
        for (const auto& [id, rt] : received)
            if (std::abs(rt - t) < std::abs(received.at(nearest) - t)) nearest = id;
        // Where the frames around it came late (this machine held up the server or the
        // client), the receive times are displaced by that much and the truth is as uncertain:
        // the tolerance grows by their lateness in whole frames (one frame where they are
        // steady, as they are on an idle machine).
        double worst = 0;
        for (std::int64_t id = std::max(c3d.first_frame, nearest - 2); id <= std::min(last, nearest + 2); ++id)
            worst = std::max(worst, late(id));
        const auto tolerance = 1 + static_cast<std::int64_t>(std::floor(worst / period + 0.5));
        if (tolerance == 1) ++strict;
        EXPECT_LE(std::abs(row.mocap_frame - nearest), tolerance)
            << "video frame " << row.video_frame << " at " << row.time_s << " s; frames around it late by " << worst << " s";
    }
    std::printf("%d of %zu video frames checked within one mocap frame (the others where receive times were late)\n",
                strict, table.frames.size());
}

}  // namespace

// The whole path: a 4 s clip played as the camera while `mofrag record` takes a served 60 Hz
// take for 3 s. Each video frame's time (from the table) is put against the mocap frames'
// receive times in the raw session log, on the same clock: the table's mocap frame must be
// the one received nearest that time, within one frame (plus, where the machine held up the
// feed, the lateness of the receive times around it). ffprobe decodes the MP4: as many
// frames as the table says, lasting frames_written / fps.
TEST(VideoRecord, TableMapsEveryVideoFrameToTheMocapFrameReceivedThenAndTheMp4HasItsFrames) {
    const auto clip = make_clip("video_e2e_clip", 4, 30);
    const auto take = actor_take();
    Server server(take);
    ASSERT_GT(server.port, 0);
    const auto dir = test::temp_dir("video_e2e");
    const auto r = test::run_command(test::mofrag_binary().string() + " record --feed " + server.feed() + " --out " +
                                     (dir / "take.c3d").string() + " --raw " + (dir / "take.mfl").string() +
                                     " --seconds 3 --video " + clip.string() + " --json");
    ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
    const auto summary = nlohmann::json::parse(r.out);
    ASSERT_TRUE(summary.contains("video")) << r.out;
    const auto& jv = summary["video"];

    const VideoTable table = replay::read_video_table(dir / "take.video.json");
    EXPECT_EQ(table.video, dir / "take.mp4");
    EXPECT_EQ(replay::read_json_file(dir / "take.video.json")["video"], "take.mp4");  // named beside the table
    EXPECT_EQ(table.source, clip.string());
    EXPECT_NE(table.format.find("320x240 at 30 fps"), std::string::npos) << table.format;
    EXPECT_EQ(table.width, 320);
    EXPECT_EQ(table.height, 240);
    EXPECT_EQ(table.fps_nominal, 30);
    EXPECT_EQ(jv["frames_written"], table.frames_written);
    EXPECT_EQ(jv["frames_captured"], table.frames_captured);
    EXPECT_EQ(jv["frames_dropped"], table.frames_dropped);
    EXPECT_EQ(jv["file"], (dir / "take.mp4").string());
    // 3 s of a 30 fps clip: most of its 90 frames (the recording's 3 s start before the first frame).
    EXPECT_GT(table.frames_written, 45);

    replay::C3dReadOptions ro;
    ro.warn = [](const std::string&) {};
    const Take c3d = replay::read_c3d(dir / "take.c3d", ro);
    EXPECT_EQ(table.mocap_first_frame, c3d.first_frame);
    EXPECT_EQ(table.mocap_rate_hz, c3d.rate_hz);
    EXPECT_EQ(c3d.rate_hz, 60);

    expect_rows_at_the_mocap_frame_received_then(table, c3d, dir / "take.mfl");

    const auto [frames, duration] = probe(dir / "take.mp4");
    EXPECT_EQ(frames, table.frames_written);
    EXPECT_NEAR(duration, static_cast<double>(table.frames_written) / table.fps_nominal, 1 / table.fps_nominal);
}

// An encoder held until the whole clip was captured: the capture thread goes on (it takes
// every frame of the file) and the queue keeps only what it can hold; frames beyond it are
// dropped and counted. The one frame the encoder held plus the queue are written, in order.
TEST(VideoRecorder, HeldEncoderNeverBlocksCaptureAndDropsWhatTheQueueCannotHold) {
    const auto clip = make_clip("video_held", 2, 30);
    SteadyClock clock;
    auto source = open_video_file(clip, clock);
    const auto out = test::temp_dir("video_held_out") / "held.mp4";
    VideoRecorderOptions o;
    o.queue_frames = 4;
    VideoRecorder* rec = nullptr;
    bool capture_was_done = false;
    o.before_write = [&](std::int64_t written) {
        if (written != 0) return;
        // Held until the capture thread is done; 60 s is far beyond the clip's 2 s.
        for (int i = 0; i < 12000 && !rec->progress().capture_ended; ++i)
            std::this_thread::sleep_for(std::chrono::milliseconds(5));
        capture_was_done = rec->progress().capture_ended;
    };
    VideoRecorder recorder(*source, out, o);
    rec = &recorder;
    recorder.start();
    for (int i = 0; i < 12000 && !recorder.progress().capture_ended; ++i)
        std::this_thread::sleep_for(std::chrono::milliseconds(5));
    recorder.stop();
    EXPECT_TRUE(capture_was_done);
    const auto r = recorder.result();
    EXPECT_EQ(r.frames_captured + r.frames_lost, 60);  // every frame of the clip reached the capture thread
    EXPECT_EQ(r.frames_written, 1 + o.queue_frames);
    EXPECT_EQ(r.frames_dropped, r.frames_captured - r.frames_written);
    EXPECT_GT(r.frames_dropped, 40);
    ASSERT_EQ(static_cast<std::int64_t>(r.times_s.size()), r.frames_written);
    for (std::size_t k = 1; k < r.times_s.size(); ++k) EXPECT_GT(r.times_s[k], r.times_s[k - 1]);
    EXPECT_EQ(r.file, out);
    EXPECT_EQ(probe(out).first, r.frames_written);
}

// An encoder slower than the camera (5 frames a second against 30): frames are dropped, the
// ones written keep increasing times, and captured = written + dropped.
TEST(VideoRecorder, SlowEncoderDropsAndCountsFrames) {
    const auto clip = make_clip("video_slow", 2, 30);
    SteadyClock clock;
    auto source = open_video_file(clip, clock);
    const auto out = test::temp_dir("video_slow_out") / "slow.mp4";
    VideoRecorderOptions o;
    o.queue_frames = 3;
    o.before_write = [](std::int64_t) { std::this_thread::sleep_for(std::chrono::milliseconds(200)); };
    VideoRecorder recorder(*source, out, o);
    recorder.start();
    for (int i = 0; i < 12000 && !recorder.progress().capture_ended; ++i)
        std::this_thread::sleep_for(std::chrono::milliseconds(5));
    recorder.stop();
    const auto r = recorder.result();
    EXPECT_GT(r.frames_dropped, 0);
    EXPECT_EQ(r.frames_captured, r.frames_written + r.frames_dropped);
    EXPECT_EQ(r.frames_captured + r.frames_lost, 60);
    for (std::size_t k = 1; k < r.times_s.size(); ++k) EXPECT_GT(r.times_s[k], r.times_s[k - 1]);
    EXPECT_EQ(probe(out).first, r.frames_written);
}

// The file source stamps each frame with the clock time it was delivered and numbers frames
// by their index in the file.
TEST(VideoFile, DeliversEveryFrameInOrderWithItsSizeAndRate) {
    const auto clip = make_clip("video_file", 1, 25);
    SteadyClock clock;
    auto source = open_video_file(clip, clock);
    EXPECT_EQ(source->info().width, 320);
    EXPECT_EQ(source->info().height, 240);
    EXPECT_EQ(source->info().fps, 25);
    EXPECT_FALSE(source->info().device_timestamps);
    source->start();
    VideoFrame f;
    std::vector<VideoFrame> got;
    while (!source->finished() && got.size() < 100)
        if (source->next(&f, 1.0)) got.push_back(f);
    ASSERT_EQ(static_cast<int>(got.size()) + source->lost(), 25);
    for (std::size_t k = 0; k < got.size(); ++k) {
        EXPECT_EQ(got[k].width, 320);
        EXPECT_EQ(got[k].bgr.size(), 320u * 240 * 3);
        if (k > 0) {
            EXPECT_GT(got[k].sequence, got[k - 1].sequence);
            EXPECT_GT(got[k].time_s, got[k - 1].time_s);
        }
    }
    EXPECT_FALSE(source->next(&f, 0.1));
}

// The error lines: one line naming what was asked and why.
TEST(VideoSources, MissingAndWrongDevicesAndFilesAreRefusedWithOneLine) {
    SteadyClock clock;
    auto message = [&](const std::string& spec) -> std::string {
        try {
            open_video_source(spec, clock);
        } catch (const IoError& e) {
            return e.what();
        }
        return "(opened)";
    };
    const auto dir = test::temp_dir("video_errors");
    test::write_file(dir / "notes.mp4", "not a video at all\n");
    test::write_file(dir / "empty.mp4", "");
    const std::map<std::string, std::string> expected = {
        {"/dev/video99", "/dev/video99: no such video device"},
        {"/dev/null", "/dev/null: not a video capture device (not a V4L2 node"},
        {"/dev/", "/dev/: not a video capture device (not a device node)"},
        {(dir / "missing.mp4").string(), "missing.mp4: no such video file"},
        {(dir / "notes.mp4").string(), "notes.mp4: not a video file OpenCV can read"},
        {(dir / "empty.mp4").string(), "empty.mp4: not a video file OpenCV can read"},
        {dir.string(), ": is a folder, not a video file"},
    };
    for (const auto& [spec, want] : expected) {
        const std::string got = message(spec);
        EXPECT_NE(got.find(want), std::string::npos) << spec << ": " << got;
        EXPECT_EQ(got.find('\n'), std::string::npos) << got;
    }
    EXPECT_THROW(open_video_source((dir / "notes.mp4").string(), clock, VideoMode{640, 480, 0}), UsageError);
}

// `record --video` with a source that does not open fails at once, before the feed is read:
// one line on stderr, exit 1, no take, no video, no table.
TEST(VideoRecord, SourceThatDoesNotOpenFailsBeforeAnythingIsRecorded) {
    const auto take = actor_take();
    const auto dir = test::temp_dir("video_cli_errors");
    test::write_file(dir / "notes.mp4", "not a video\n");
    Server server(take);
    ASSERT_GT(server.port, 0);
    const std::vector<std::pair<std::string, std::string>> cases = {
        {"/dev/video99", "no such video device"},
        {"/dev/null", "not a video capture device"},
        {(dir / "notes.mp4").string(), "not a video file"},
        {(dir / "missing.mp4").string(), "no such video file"},
    };
    for (const auto& [spec, want] : cases) {
        const auto r = test::run_command(test::mofrag_binary().string() + " record --feed " + server.feed() +
                                         " --out " + (dir / "take.c3d").string() + " --raw " +
                                         (dir / "take.mfl").string() + " --seconds 2 --video " + spec);
        EXPECT_EQ(r.exit_code, 1) << spec;
        EXPECT_EQ(lines(r.err), 1) << r.err;
        EXPECT_EQ(r.err.rfind("mofrag: " + spec + ": ", 0), 0u) << r.err;
        EXPECT_NE(r.err.find(want), std::string::npos) << r.err;
        EXPECT_TRUE(r.out.empty()) << r.out;
        for (const char* f : {"take.c3d", "take.mfl", "take.mp4", "take.avi", "take.video.json"})
            EXPECT_FALSE(fs::exists(dir / f)) << spec << ": " << f;
    }
    const auto r = test::run_command(test::mofrag_binary().string() + " record --feed " + server.feed() + " --out " +
                                     (dir / "take.c3d").string() + " --video " + (dir / "notes.mp4").string() +
                                     " --video-size 640x480@30");
    EXPECT_EQ(r.exit_code, 2) << r.err;
    EXPECT_FALSE(fs::exists(dir / "take.c3d"));
}

// The table of a made-up recording: times and mocap frames by hand (100 Hz, first frame 1,
// 50 frames, the first frame received at 10 s), then written and read back unchanged.
TEST(VideoFrameTable, MapsTimesToNearestMocapFrameClampedAndRoundTrips) {
    const auto dir = test::temp_dir("video_table");
    VideoRecordResult v;
    v.file = dir / "take.mp4";
    v.source.source = "/dev/video0";
    v.source.format = "/dev/video0 (Cam): MJPG 1280x720 at 30 fps, 4 mmap buffers, driver time stamps (monotonic)";
    v.source.width = 1280;
    v.source.height = 720;
    v.fps = 30;
    v.times_s = {9.99, 10.0, 10.004, 10.006, 10.2449, 10.2451, 10.5};
    v.frames_captured = 9;
    v.frames_written = 7;
    v.frames_dropped = 2;
    MocapTimeline m{10.0, 100, 1, 50};
    const auto t = frame_table(v, m, dir / "take.video.json");
    EXPECT_EQ(t.video, v.file);
    const std::vector<std::int64_t> want = {1, 1, 1, 2, 25, 26, 50};
    ASSERT_EQ(t.frames.size(), want.size());
    for (std::size_t k = 0; k < want.size(); ++k) {
        EXPECT_EQ(t.frames[k].video_frame, static_cast<std::int64_t>(k));
        EXPECT_DOUBLE_EQ(t.frames[k].time_s, v.times_s[k] - 10.0);
        EXPECT_EQ(t.frames[k].mocap_frame, want[k]) << k;
    }
    // Written and read back by the one table reader (replay/video_table.h).
    write_frame_table(dir / "take.video.json", v, m);
    const VideoTable back = replay::read_video_table(dir / "take.video.json");
    EXPECT_EQ(back.video, dir / "take.mp4");
    EXPECT_EQ(back.source, t.source);
    EXPECT_EQ(back.format, t.format);
    EXPECT_EQ(back.width, 1280);
    EXPECT_EQ(back.height, 720);
    EXPECT_EQ(back.fps_nominal, 30);
    EXPECT_EQ(back.frames_captured, 9);
    EXPECT_EQ(back.frames_written, 7);
    EXPECT_EQ(back.frames_dropped, 2);
    EXPECT_EQ(back.mocap_rate_hz, 100);
    EXPECT_EQ(back.mocap_first_frame, 1);
    ASSERT_EQ(back.frames.size(), t.frames.size());
    for (std::size_t k = 0; k < t.frames.size(); ++k) EXPECT_EQ(back.frames[k], t.frames[k]);  // exact: shortest round-trip digits
    // The documented keys, as another program reads them.
    const auto j = nlohmann::json::parse(test::read_file(dir / "take.video.json"));
    for (const char* key : {"version", "video", "source", "format", "width", "height", "fps_nominal", "frames_captured",
                            "frames_written", "frames_dropped", "mocap_rate_hz", "mocap_first_frame", "frames"})
        EXPECT_TRUE(j.contains(key)) << key;
    EXPECT_EQ(j.size(), 13u);
    EXPECT_EQ(j["video"], "take.mp4");
    EXPECT_EQ(j["frames"][3], nlohmann::json::parse("[3, " + nlohmann::json(v.times_s[3] - 10.0).dump() + ", 2]"));

    // A video in a folder below the table's is named relative to it, and read back there.
    v.file = dir / "video" / "take.mp4";
    write_frame_table(dir / "sub.video.json", v, m);
    EXPECT_EQ(nlohmann::json::parse(test::read_file(dir / "sub.video.json"))["video"], "video/take.mp4");
    EXPECT_EQ(replay::read_video_table(dir / "sub.video.json").video, dir / "video" / "take.mp4");
    EXPECT_THROW(frame_table(v, MocapTimeline{0, 0, 1, 50}, dir / "x.json"), UsageError);
}

TEST(VideoMode, ParsesSizeAndRate) {
    auto m = parse_video_mode("1280x720@30");
    EXPECT_EQ(m.width, 1280);
    EXPECT_EQ(m.height, 720);
    EXPECT_EQ(m.fps, 30);
    m = parse_video_mode("640x480");
    EXPECT_EQ(m.width, 640);
    EXPECT_EQ(m.fps, 0);
    m = parse_video_mode("@59.94");
    EXPECT_EQ(m.width, 0);
    EXPECT_DOUBLE_EQ(m.fps, 59.94);
    for (const char* bad : {"", "1280", "1280x", "x720", "1280x720@", "1280x720@0", "0x0", "1280x720@30fps", "axb"})
        EXPECT_THROW(parse_video_mode(bad), UsageError) << bad;
}

// The one object behind `record --video`, `session --video` and `view --feed --video`: a clip
// played as the camera, two takes recorded from it one after the other. Each take's table maps
// every video frame to the mocap frame of its time on the take's timeline (worked out here
// from the frame times the recorder reports), and ffprobe finds as many frames in its MP4 as
// the table has rows. A take kept without frames, and a discarded one, leave nothing.
TEST(ReferenceVideo, RecordsEachTakeBesideItAndLeavesNothingForTakesNotKept) {
    const auto clip = make_clip("refvideo_clip", 6, 30);
    const auto dir = test::temp_dir("refvideo");
    SteadyClock clock;
    ReferenceVideo video(clip.string(), clock);
    EXPECT_EQ(video.info().width, 320);
    EXPECT_EQ(ReferenceVideo::video_path_for(dir / "a.c3d"), dir / "a.mp4");
    EXPECT_EQ(ReferenceVideo::table_path_for(dir / "a.c3d"), dir / "a.video.json");
    for (const char* name : {"a", "b"}) {
        SCOPED_TRACE(name);
        const double t0 = clock.now_s();
        video.start(dir / (std::string(name) + ".c3d"));
        EXPECT_TRUE(video.recording());
        std::this_thread::sleep_for(std::chrono::milliseconds(1000));
        video.stop();
        // A 100 Hz take of 1 s from t0 + 0.1 s, numbered from 5.
        const MocapTimeline m{t0 + 0.1, 100, 5, 100};
        const TakeVideo tv = video.finish(m);
        EXPECT_FALSE(video.recording());
        EXPECT_TRUE(tv.problem.empty()) << tv.problem;
        ASSERT_EQ(tv.table, dir / (std::string(name) + ".video.json"));
        EXPECT_EQ(tv.video.file, dir / (std::string(name) + ".mp4"));
        EXPECT_GT(tv.video.frames_written, 20);
        const VideoTable table = replay::read_video_table(tv.table);
        ASSERT_EQ(static_cast<std::int64_t>(table.frames.size()), tv.video.frames_written);
        for (std::size_t k = 0; k < table.frames.size(); ++k) {
            const double t = tv.video.times_s[k] - m.first_frame_time_s;
            EXPECT_DOUBLE_EQ(table.frames[k].time_s, t);
            const std::int64_t want = 5 + std::clamp<std::int64_t>(std::llround(t * 100), 0, 99);
            EXPECT_EQ(table.frames[k].mocap_frame, want) << k;
        }
        EXPECT_EQ(probe(tv.video.file).first, table.frames_written);
    }
    // A take that kept no frame: no video, no table.
    video.start(dir / "c.c3d");
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
    const TakeVideo none = video.finish({0, 100, 1, 0});
    EXPECT_TRUE(none.table.empty());
    EXPECT_TRUE(none.video.file.empty());
    EXPECT_FALSE(fs::exists(dir / "c.mp4"));
    EXPECT_FALSE(fs::exists(dir / "c.video.json"));
    // A discarded take: nothing either.
    video.start(dir / "d.c3d");
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
    video.discard();
    EXPECT_FALSE(fs::exists(dir / "d.mp4"));
    // The source is opened up front: a missing one is one line, and nothing is written.
    try {
        ReferenceVideo missing((dir / "missing.mp4").string(), clock);
        ADD_FAILURE() << "opened a missing file";
    } catch (const IoError& e) {
        const std::string what = e.what();
        EXPECT_NE(what.find("missing.mp4: no such video file"), std::string::npos) << what;
        EXPECT_EQ(what.find('\n'), std::string::npos) << what;
    }
    EXPECT_EQ(std::distance(fs::directory_iterator(dir), fs::directory_iterator()), 4);  // a and b, video and table
}

// `record --trigger`: the take waits for the pedal. A keyboard pedal's input reports, byte for
// byte as it sends them (space pressed and released, m pressed and released), decoded with
// the default map, are the recording's commands, one report a poll: start at poll 30, marks
// at polls 90 and 150, stop at poll 210, while a served 60 Hz take comes over TCP (a poll per
// frame received). The C3D starts at the frame received with the start (the raw log holds
// the frames before it), holds 180 frames and its two marks 60 and 120 frames in; the
// reference video, started with the take's first frame, maps every row to the mocap frame
// received nearest its time and ffprobe finds its frames.
TEST(TriggerRecord, PedalReportsStartMarkAndStopTheTakeAndItsVideo) {
    const auto clip = make_clip("trigger_record_clip", 10, 30);
    const auto take = actor_take();
    Server server(take);
    ASSERT_GT(server.port, 0);
    const auto dir = test::temp_dir("trigger_record");
    const std::vector<std::uint8_t> space_down = {0, 0, 0x2c, 0, 0, 0, 0, 0}, m_down = {0, 0, 0x10, 0, 0, 0, 0, 0},
                                    up = {0, 0, 0, 0, 0, 0, 0, 0};
    const std::map<int, std::vector<std::uint8_t>> reports = {{30, space_down}, {31, up},  {90, m_down}, {91, up},
                                                              {150, m_down},    {151, up}, {210, space_down}, {211, up}};
    const ButtonMap map = default_pedal_map();
    ReportDecoder decoder(map);
    int polls = 0, first_frame_poll = -1;
    std::vector<std::string> given;

    SteadyClock clock;
    ReferenceVideo video(clip.string(), clock);
    capture::FeedRecordOptions o;
    o.client.port = server.port;
    o.client.clock = &clock;
    o.client.next_timeout_s = 0.1;
    o.out = dir / "take.c3d";
    o.raw = dir / "take.mfl";
    o.feed = server.feed();
    o.wait_for_start = true;
    o.commands = [&]() -> std::vector<TakeCommand> {
        const int k = polls++;
        const auto it = reports.find(k);
        if (it == reports.end()) return {};
        std::vector<ButtonEvent> events;
        EXPECT_TRUE(decoder.feed(it->second, &events));
        std::vector<TakeCommand> out = actions_for(map, events);
        for (TriggerAction a : out) given.emplace_back(action_name(a));
        return out;
    };
    o.on_first_frame = [&](double) {
        first_frame_poll = polls - 1;
        video.start(o.out);
    };
    o.on_end = [&] { video.stop(); };
    const auto s = capture::record_feed(o);
    EXPECT_EQ(given, (std::vector<std::string>{"toggle", "mark", "mark", "toggle"}));
    EXPECT_TRUE(s.started);
    EXPECT_TRUE(s.stopped_by_command);
    EXPECT_EQ(s.marks, 2);
    EXPECT_GE(first_frame_poll, 30);  // the poll of the start, unless the feed was silent then
    EXPECT_LE(first_frame_poll, 32);
    ASSERT_TRUE(s.first_frame_time_s);
    const TakeVideo tv = video.finish({*s.first_frame_time_s, s.file.rate_hz, s.file.first_frame, s.file.frames});
    EXPECT_TRUE(tv.problem.empty()) << tv.problem;

    replay::C3dReadOptions ro;
    ro.warn = [](const std::string&) {};
    const Take c3d = replay::read_c3d(dir / "take.c3d", ro);
    // Polls 30..209 took a frame each (a poll without one is a 0.1 s silence of the feed).
    EXPECT_NEAR(static_cast<double>(c3d.frame_count()), 180, 2);
    ASSERT_EQ(c3d.events.size(), 2u);
    EXPECT_EQ(c3d.events[0].label, "Mark");
    EXPECT_NEAR(c3d.events[0].time_s, 60 / c3d.rate_hz, 2 / c3d.rate_hz);
    EXPECT_NEAR(c3d.events[1].time_s, 120 / c3d.rate_hz, 2 / c3d.rate_hz);
    // The frames before the start were received (the raw log has them) and not recorded.
    const auto log = capture::read_session_log(dir / "take.mfl");
    std::int64_t malformed = 0;
    capture::wire::ServerPacket p;
    capture::FrameAssembler assembler;
    MarkerFrame f;
    std::int64_t first_received = -1;
    for (const auto& tp : capture::session_frame_packets(log, &malformed)) {
        ASSERT_TRUE(capture::wire::decode_server_packet(tp.bytes.data(), tp.bytes.size(), p).ok());
        ASSERT_TRUE(assembler.assemble(p, tp.time_s, f));
        if (first_received < 0) first_received = f.index;
    }
    EXPECT_NEAR(static_cast<double>(c3d.first_frame - first_received), 30, 2);

    const VideoTable table = replay::read_video_table(dir / "take.video.json");
    EXPECT_EQ(table.mocap_first_frame, c3d.first_frame);
    expect_rows_at_the_mocap_frame_received_then(table, c3d, dir / "take.mfl");
    EXPECT_EQ(probe(dir / "take.mp4").first, table.frames_written);
    EXPECT_NEAR(static_cast<double>(table.frames_written), c3d.frame_count() / c3d.rate_hz * 30, 10);
}

// `record --trigger` without its device: one line naming it and why, exit 1, before the feed
// is reached or the video opened; nothing written.
TEST(TriggerRecord, WithoutThePedalFailsAtOnceAndRecordsNothing) {
    const auto dir = test::temp_dir("trigger_record_missing");
    const auto clip = make_clip("trigger_record_missing_clip", 1, 30);
    const auto r = test::run_command(test::mofrag_binary().string() + " record --feed 127.0.0.1:9 --out " +
                                     (dir / "take.c3d").string() + " --raw " + (dir / "take.mfl").string() +
                                     " --video " + clip.string() + " --trigger 0c45:7403");
    EXPECT_EQ(r.exit_code, 1) << r.err;
    EXPECT_EQ(lines(r.err), 1) << r.err;
    EXPECT_EQ(r.err.rfind("mofrag: ", 0), 0u) << r.err;
    EXPECT_NE(r.err.find("trigger 0c45:7403"), std::string::npos) << r.err;
    const bool reason = r.err.find("no such USB device") != std::string::npos || r.err.find("no USB on this machine") != std::string::npos;
    EXPECT_TRUE(reason) << r.err;
    EXPECT_TRUE(r.out.empty()) << r.out;
    EXPECT_TRUE(fs::is_empty(dir));
    // A bad spec is a usage error.
    const auto u = test::run_command(test::mofrag_binary().string() + " record --feed 127.0.0.1:9 --out " +
                                     (dir / "take.c3d").string() + " --trigger pedal");
    EXPECT_EQ(u.exit_code, 2) << u.err;
    EXPECT_TRUE(fs::is_empty(dir));
}

// The live view of `view --feed --video`: every frame the source delivers reaches it, in order,
// between takes (read by the object's own thread) and during one (by the recorder's capture
// thread: every frame the recording wrote was seen), never from two threads at once.
TEST(ReferenceVideo, PreviewGetsEveryFrameBetweenAndDuringTakes) {
    const auto clip = make_clip("refvideo_preview_clip", 4, 30);
    const auto dir = test::temp_dir("refvideo_preview");
    SteadyClock clock;
    std::mutex mutex;
    std::vector<std::pair<std::int64_t, double>> got;  // sequence, time
    std::atomic<int> inside{0};
    std::atomic<bool> overlapped{false};
    TakeVideo tv;
    {
        ReferenceVideo video(clip.string(), clock);
        video.preview([&](const VideoFrame& f) {
            if (inside.fetch_add(1) != 0) overlapped = true;
            {
                std::lock_guard lock(mutex);
                got.emplace_back(f.sequence, f.time_s);
            }
            inside.fetch_sub(1);
        });
        std::this_thread::sleep_for(std::chrono::milliseconds(600));
        video.start(dir / "a.c3d");
        std::this_thread::sleep_for(std::chrono::milliseconds(900));
        video.stop();
        tv = video.finish({0, 100, 1, 100});
        std::this_thread::sleep_for(std::chrono::milliseconds(600));
    }
    std::lock_guard lock(mutex);
    EXPECT_FALSE(overlapped.load());
    ASSERT_GT(got.size(), 30u);
    for (std::size_t k = 1; k < got.size(); ++k) EXPECT_GT(got[k].first, got[k - 1].first) << k;
    ASSERT_GT(tv.video.frames_written, 10);
    std::vector<double> seen;
    for (const auto& g : got) seen.push_back(g.second);
    for (double t : tv.video.times_s) EXPECT_TRUE(std::binary_search(seen.begin(), seen.end(), t)) << t;
    const auto before = std::count_if(seen.begin(), seen.end(), [&](double t) { return t < tv.video.times_s.front(); });
    const auto after = std::count_if(seen.begin(), seen.end(), [&](double t) { return t > tv.video.times_s.back(); });
    EXPECT_GT(before, 5);
    EXPECT_GT(after, 5);
}
