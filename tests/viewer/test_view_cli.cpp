// End-to-end checks of `mofrag view` and `mofrag render` under a display (Xvfb): generated
// takes of the procedural face, a loopback feed, screenshots checked pixel by pixel.
#include <gtest/gtest.h>
#include <stb_image.h>

#include <cmath>
#include <nlohmann/json.hpp>

#include "capture/vicon_server.h"
#include "display.h"
#include "image_checks.h"
#include "scene.h"
#include "replay/c3d.h"
#include "replay/obj.h"
#include "replay/pc2.h"
#include "replay/wav.h"
#include "sim/face_rig.h"
#include "tests/support/test_support.h"

using namespace mofrag;
namespace fs = std::filesystem;

namespace {

// A take of the procedural rig opening and closing its jaw, with the whole head moving;
// `occlude_row` is hidden for frames [20, occlude_end), every marker for frames
// [90, 90 + rate) (when occlude_end ≤ 90).
Take face_take(double rate = 60, int frames = 240, int occlude_row = 10, int occlude_end = 80) {
    static const sim::FaceRig rig = sim::procedural_rig();
    Take t;
    t.layout = rig.layout;
    t.rate_hz = rate;
    for (int k = 0; k < frames; ++k) {
        double time = k / rate;
        sim::ArkitWeights w{{"jawOpen", 0.5 + 0.5 * std::sin(2 * M_PI * time)}};
        Positions P = sim::marker_positions(rig, w);
        Eigen::Isometry3d head = Eigen::Isometry3d::Identity();
        head.rotate(Eigen::AngleAxisd(0.2 * std::sin(time), Eigen::Vector3d::UnitY()));
        head.translation() = Eigen::Vector3d(10 * std::sin(0.5 * time), 1500, 200);
        MarkerFrame f(t.layout.size());
        f.index = k + 1;
        f.source_time_s = f.receive_time_s = time;
        for (int i = 0; i < P.rows(); ++i) {
            bool hidden = (i == occlude_row && k >= 20 && k < occlude_end) ||
                          (occlude_end <= 90 && k >= 90 && k < 90 + static_cast<int>(rate));
            if (!hidden) f.set(i, head * Eigen::Vector3d(P.row(i).transpose()));
        }
        t.frames.push_back(std::move(f));
    }
    return t;
}

using test::load_png;

std::string bin() { return test::mofrag_binary().string(); }

void expect_face_screenshot(const fs::path& png) {
    viewer::Image im = load_png(png);
    ASSERT_GT(im.width, 0) << "no readable screenshot at " << png;
    // The face sits in the middle of the window (panels are on the sides).
    EXPECT_GT(test::grey_variance(im, im.width * 2 / 5, im.height / 4, im.width * 3 / 5, im.height * 3 / 4), 30.0);
    EXPECT_GT(test::pixels_like(im, viewer::state_color(SampleState::Measured)), 20);
}

}  // namespace

TEST(ViewCli, OpensOnAReplayAndShowsTheFace) {
    MOFRAG_DISPLAY_OR_SKIP();
    auto dir = test::temp_dir("view");
    replay::write_c3d(dir / "take.c3d", face_take());
    auto r = test::run_command(bin() + " view " + (dir / "take.c3d").string() + " --screenshot " +
                               (dir / "shot.png").string() + " --after-frames 40 --json");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    auto j = nlohmann::json::parse(r.out);
    EXPECT_GT(j["states_seen"].get<int>(), 1);
    expect_face_screenshot(dir / "shot.png");
    if (const char* keep = std::getenv("MOFRAG_VIEWER_DUMP")) fs::copy_file(dir / "shot.png", fs::path(keep) / "view_replay.png", fs::copy_options::overwrite_existing);
}

TEST(ViewCli, RecordButtonWritesAReadableC3d) {
    MOFRAG_DISPLAY_OR_SKIP();
    auto dir = test::temp_dir("rec");
    Take t = face_take();
    replay::write_c3d(dir / "take.c3d", t);
    auto r = test::run_command(bin() + " view " + (dir / "take.c3d").string() + " --record-after-frames 5" +
                               " --exit-after-frames 90 --record " + (dir / "rec.c3d").string() + " --json");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    ASSERT_TRUE(fs::exists(dir / "rec.c3d")) << r.out;
    Take rec = replay::read_c3d(dir / "rec.c3d");
    EXPECT_EQ(rec.layout.names(), t.layout.names());
    EXPECT_GT(rec.frame_count(), 5);
    EXPECT_NEAR(rec.rate_hz, t.rate_hz, 1e-6);
    // The recorded positions are frames of the source take (by frame number).
    const MarkerFrame& f = rec.frames.front();
    std::int64_t src = f.index - t.frames.front().index;
    ASSERT_GE(src, 0);
    ASSERT_LT(src, t.frame_count());
    const MarkerFrame& g = t.frames[static_cast<size_t>(src)];
    for (int i = 0; i < g.size(); ++i)
        if (g.valid(i) && f.valid(i)) {
            EXPECT_LT((f.P.row(i) - g.P.row(i)).norm(), 0.01);
        }
}

TEST(ViewCli, SurvivesAllMarkersOccludedAndAResize) {
    MOFRAG_DISPLAY_OR_SKIP();
    auto dir = test::temp_dir("occl");
    // Start inside the all-occluded second: frames 90..150 of a 60 Hz take.
    Take t = face_take();
    t.frames.erase(t.frames.begin(), t.frames.begin() + 85);
    replay::write_c3d(dir / "take.c3d", t);
    auto r = test::run_command(bin() + " view " + (dir / "take.c3d").string() +
                               " --resize-after-frames 10 --exit-after-frames 150 --json");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    auto j = nlohmann::json::parse(r.out);
    EXPECT_EQ(j["width"].get<int>(), 640);
    EXPECT_EQ(j["height"].get<int>(), 480);
}

TEST(ViewCli, AFeedNobodyServesIsOneLineNamingItAndExit1) {
    MOFRAG_DISPLAY_OR_SKIP();
    int port = 0;
    {
        // A port that was free a moment ago and that nobody listens on now.
        capture::ServerOptions so;
        so.port = 0;
        so.log = [](const std::string&) {};
        capture::ViconServer server(capture::take_script(face_take(60, 10), "face"), so);
        server.start();
        port = server.port();
    }
    const std::string feed = "127.0.0.1:" + std::to_string(port);
    auto r = test::run_command("timeout 60 " + bin() + " view --feed " + feed + " --json");
    EXPECT_EQ(r.exit_code, 1) << r.err;
    EXPECT_NE(r.err.find("mofrag: view: cannot reach the feed " + feed + ": connection refused\n"), std::string::npos)
        << r.err;
    EXPECT_EQ(r.err.find("no frames arrived"), std::string::npos) << r.err;
}

TEST(ViewCli, LoopbackFeedThatDisconnectsAndReconnects) {
    MOFRAG_DISPLAY_OR_SKIP();
    auto dir = test::temp_dir("feed");
    capture::ServerOptions so;
    so.port = 0;
    so.loop = true;
    so.disconnect_every_s = 0.7;
    so.log = [](const std::string&) {};
    capture::ViconServer server(capture::take_script(face_take(120, 480, 10, 470), "face"), so);
    server.start();
    auto r = test::run_command(bin() + " view --feed 127.0.0.1:" + std::to_string(server.port()) + " --screenshot " +
                               (dir / "feed.png").string() + " --after-frames 120 --json");
    server.stop();
    ASSERT_EQ(r.exit_code, 0) << r.err;
    auto j = nlohmann::json::parse(r.out);
    EXPECT_GT(j["frames_processed"].get<int>(), 60);
    EXPECT_GT(server.stats().forced_disconnects, 0u);
    expect_face_screenshot(dir / "feed.png");
    // The occluded marker is drawn as a red ring.
    EXPECT_GT(test::pixels_like(load_png(dir / "feed.png"), viewer::state_color(SampleState::Occluded)), 3);
    if (const char* keep = std::getenv("MOFRAG_VIEWER_DUMP")) fs::copy_file(dir / "feed.png", fs::path(keep) / "view_feed.png", fs::copy_options::overwrite_existing);
}

// A synthesis output folder (NAME.c3d + NAME.wav of the same length).
fs::path synthesis_folder(const std::string& tag, double seconds) {
    auto dir = test::temp_dir(tag);
    const int frames = static_cast<int>(std::lround(seconds * 60));
    replay::write_c3d(dir / "synth.c3d", face_take(60, frames, 10, frames));
    Audio a;
    a.sample_rate = 16000;
    a.samples.resize(static_cast<size_t>(seconds * a.sample_rate));
    for (size_t i = 0; i < a.samples.size(); ++i) a.samples[i] = 0.3f * static_cast<float>(std::sin(i * 0.05));
    replay::write_wav(dir / "synth.wav", a);
    return dir;
}

TEST(ViewCli, SynthesisFolderPlaysItsAudioOnAnAlsaDevice) {
    MOFRAG_DISPLAY_OR_SKIP();
    auto dir = synthesis_folder("synth_audio", 2.0);
    auto r = test::run_command(bin() + " view " + dir.string() + " --audio-device null --exit-after-frames 40 --json");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_EQ(r.err.find("audio off"), std::string::npos) << r.err;
    auto j = nlohmann::json::parse(r.out);
    ASSERT_TRUE(j.contains("audio")) << r.out;
    EXPECT_TRUE(j["audio"]["playing"].get<bool>());
    EXPECT_EQ(j["audio"]["device"], "null");
    EXPECT_EQ(fs::path(j["audio"]["file"].get<std::string>()).filename(), "synth.wav");
    EXPECT_GT(j["audio"]["position_s"].get<double>(), 0.0);  // the clock ran while the window was open
    EXPECT_GT(j["audio"]["written_s"].get<double>(), 0.0);   // and PCM reached the device
}

TEST(ViewCli, NoAudioDeviceMeansSilentWithOneLine) {
    MOFRAG_DISPLAY_OR_SKIP();
    auto dir = synthesis_folder("synth_silent", 1.0);
    auto r = test::run_command(bin() + " view " + dir.string() + " --audio-device no_such_pcm --screenshot " +
                               (dir / "shot.png").string() + " --after-frames 30 --json");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    EXPECT_NE(r.err.find("audio off"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("no_such_pcm"), std::string::npos) << r.err;
    auto j = nlohmann::json::parse(r.out);
    EXPECT_FALSE(j["audio"]["playing"].get<bool>());
    expect_face_screenshot(dir / "shot.png");  // the take still plays
}

TEST(ViewCli, ShowSurfaceDrawsTheBezierControlSurface) {
    MOFRAG_DISPLAY_OR_SKIP();
    auto dir = test::temp_dir("surface");
    Take t = face_take(60, 60, -1, 0);
    replay::write_c3d(dir / "take.c3d", t);
    auto shot = [&](const std::string& flags, const std::string& name) {
        auto r = test::run_command(bin() + " view " + (dir / "take.c3d").string() + " " + flags + " --screenshot " +
                                   (dir / name).string() + " --after-frames 5");
        EXPECT_EQ(r.exit_code, 0) << r.err;
        return load_png(dir / name);
    };
    viewer::Image plain = shot("--no-triangulation", "plain.png");
    viewer::Image surface = shot("--no-triangulation --show-surface", "surface.png");
    ASSERT_GT(plain.width, 0);
    ASSERT_EQ(surface.width, plain.width);
    // The overlay's orange iso-lines appear over the face and nowhere without the flag.
    const std::array<float, 3> orange{0.98f, 0.62f, 0.18f};
    EXPECT_LT(test::pixels_like(plain, orange, 0.04), 20);
    EXPECT_GT(test::pixels_like(surface, orange, 0.04), 500);
    if (const char* keep = std::getenv("MOFRAG_VIEWER_DUMP")) fs::copy_file(dir / "surface.png", fs::path(keep) / "view_surface.png", fs::copy_options::overwrite_existing);
}

TEST(ViewCli, NoDisplayIsOneClearLine) {
    auto dir = test::temp_dir("nodisp");
    replay::write_c3d(dir / "take.c3d", face_take(60, 10));
    auto r = test::run_command("env -u DISPLAY -u WAYLAND_DISPLAY " + bin() + " view " + (dir / "take.c3d").string());
    EXPECT_EQ(r.exit_code, 1);
    EXPECT_NE(r.err.find("no display"), std::string::npos) << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
}

TEST(RenderCli, Mp4DurationMatchesTheAudio) {
    MOFRAG_DISPLAY_OR_SKIP();
    auto dir = test::temp_dir("render");
    replay::write_c3d(dir / "take.c3d", face_take(60, 60));
    Audio a;
    a.sample_rate = 16000;
    const double seconds = 1.37;  // not a whole number of 30 fps frames
    a.samples.resize(static_cast<size_t>(seconds * a.sample_rate));
    for (size_t i = 0; i < a.samples.size(); ++i) a.samples[i] = 0.3f * static_cast<float>(std::sin(i * 0.05));
    replay::write_wav(dir / "a.wav", a);
    auto r = test::run_command(bin() + " render " + (dir / "take.c3d").string() + " --out " +
                               (dir / "out.mp4").string() + " --audio " + (dir / "a.wav").string() +
                               " --size 320x240 --fps 30 --json");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    auto probe = [&](const std::string& stream) {
        auto p = test::run_command("ffprobe -v error -select_streams " + stream +
                                   " -show_entries stream=duration -of csv=p=0 " + (dir / "out.mp4").string());
        return std::stod(p.out);
    };
    double video = probe("v:0"), audio = probe("a:0");
    EXPECT_NEAR(video, seconds, 1.0 / 30 + 1e-3);
    EXPECT_NEAR(audio, seconds, 1.0 / 30 + 1e-3);
}

TEST(RenderCli, PngSequenceShowsTheFaceAndMarkers) {
    MOFRAG_DISPLAY_OR_SKIP();
    auto dir = test::temp_dir("pngs");
    replay::write_c3d(dir / "take.c3d", face_take(60, 30));
    auto r = test::run_command(bin() + " render " + (dir / "take.c3d").string() + " --out " +
                               (dir / "frames").string() + "/ --size 320x240 --fps 30 --markers");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    // 30 frames at 60 Hz = 0.5 s → 15 frames at 30 fps.
    int n = 0;
    for (const auto& e : fs::directory_iterator(dir / "frames")) n += e.path().extension() == ".png";
    EXPECT_EQ(n, 15);
    viewer::Image im = load_png(dir / "frames" / "frame_000001.png");
    ASSERT_EQ(im.width, 320);
    EXPECT_GT(test::grey_variance(im, 110, 60, 210, 180), 30.0);
    EXPECT_GT(test::pixels_like(im, viewer::state_color(SampleState::Measured)), 20);
}

namespace {

// An ellipsoid OBJ and a PC2 of it sliding along +x by `step_mm` per frame.
void write_sliding_cache(const fs::path& obj, const fs::path& pc2, int frames, double step_mm) {
    Mesh m = test::ellipsoid_mesh(60, 80, 55, 24, 32);
    replay::write_obj(obj, m);
    replay::Pc2Writer w(pc2, m.vertex_count());
    for (int k = 0; k < frames; ++k) {
        Eigen::MatrixX3d V = m.V;
        V.col(0).array() += step_mm * k;
        w.write(V);
    }
    w.close();
}

std::int64_t probe_frames(const fs::path& mp4) {
    auto p = test::run_command("ffprobe -v error -count_frames -select_streams v:0 -show_entries "
                               "stream=nb_read_frames -of csv=p=0 " + mp4.string());
    return std::stoll(p.out);
}

double probe_duration(const fs::path& mp4, const std::string& stream) {
    auto p = test::run_command("ffprobe -v error -select_streams " + stream +
                               " -show_entries stream=duration -of csv=p=0 " + mp4.string());
    return std::stod(p.out);
}

}  // namespace

TEST(RenderCli, PointCacheGivesOneVideoFramePerCacheFrame) {
    MOFRAG_DISPLAY_OR_SKIP();
    auto dir = test::temp_dir("pc2");
    write_sliding_cache(dir / "neutral.obj", dir / "face.pc2", 45, 1.0);
    // 45 cache frames at 30 Hz rendered at 30 fps: 45 video frames, 1.5 s.
    auto r = test::run_command(bin() + " render " + (dir / "face.pc2").string() + " --mesh " +
                               (dir / "neutral.obj").string() + " --rate 30 --fps 30 --size 320x240 --out " +
                               (dir / "out.mp4").string() + " --json");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_EQ(probe_frames(dir / "out.mp4"), 45);
    EXPECT_NEAR(probe_duration(dir / "out.mp4", "v:0"), 1.5, 1.0 / 30 + 1e-3);
    // The same cache at 60 Hz lasts 0.75 s: ceil(0.75 × 30) = 23 frames at 30 fps.
    r = test::run_command(bin() + " render " + (dir / "face.pc2").string() + " --mesh " +
                          (dir / "neutral.obj").string() + " --rate 60 --fps 30 --size 320x240 --out " +
                          (dir / "out60.mp4").string());
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_EQ(probe_frames(dir / "out60.mp4"), 23);
}

TEST(RenderCli, PointCacheWithAudioTakesTheAudiosLength) {
    MOFRAG_DISPLAY_OR_SKIP();
    auto dir = test::temp_dir("pc2a");
    write_sliding_cache(dir / "neutral.obj", dir / "face.pc2", 50, 0.5);
    Audio a;
    a.sample_rate = 16000;
    a.samples.assign(static_cast<size_t>(1.25 * a.sample_rate), 0.1f);
    replay::write_wav(dir / "speech.wav", a);
    // No --rate: the 50 frames are spread over the 1.25 s of audio (40 Hz).
    auto r = test::run_command(bin() + " render " + (dir / "face.pc2").string() + " --mesh " +
                               (dir / "neutral.obj").string() + " --audio " + (dir / "speech.wav").string() +
                               " --fps 24 --size 320x240 --out " + (dir / "out.mp4").string() + " --json");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    auto j = nlohmann::json::parse(r.out);
    EXPECT_NEAR(j["input_rate_hz"].get<double>(), 40.0, 1e-9);
    EXPECT_EQ(probe_frames(dir / "out.mp4"), 30);  // 1.25 s × 24 fps
    EXPECT_NEAR(probe_duration(dir / "out.mp4", "v:0"), 1.25, 1.0 / 24 + 1e-3);
    EXPECT_NEAR(probe_duration(dir / "out.mp4", "a:0"), 1.25, 1.0 / 24 + 1e-3);
}

TEST(RenderCli, PointCacheFramesFollowTheCache) {
    MOFRAG_DISPLAY_OR_SKIP();
    auto dir = test::temp_dir("pc2png");
    write_sliding_cache(dir / "neutral.obj", dir / "face.pc2", 5, 12.0);
    auto r = test::run_command(bin() + " render " + (dir / "face.pc2").string() + " --mesh " +
                               (dir / "neutral.obj").string() + " --rate 10 --fps 10 --size 320x240 --out " +
                               (dir / "frames").string() + "/");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    // The camera is framed on the first frame; the mesh slides to +x (screen right) after it.
    double last = -1;
    for (int k = 1; k <= 5; ++k) {
        char name[32];
        std::snprintf(name, sizeof name, "frame_%06d.png", k);
        viewer::Image im = load_png(dir / "frames" / name);
        ASSERT_EQ(im.width, 320) << name;
        const auto* bg = im.pixel(0, 0);
        double sx = 0, n = 0;
        for (int y = 0; y < im.height; ++y)
            for (int x = 0; x < im.width; ++x) {
                const auto* p = im.pixel(x, y);
                if (std::abs(p[0] - bg[0]) + std::abs(p[1] - bg[1]) + std::abs(p[2] - bg[2]) > 30) {
                    sx += x;
                    ++n;
                }
            }
        ASSERT_GT(n, 1000) << name << ": no mesh drawn";
        EXPECT_GT(sx / n, last + 3) << name;
        last = sx / n;
    }
}

TEST(RenderCli, PointCacheOfAnotherMeshIsAUsageError) {
    auto dir = test::temp_dir("pc2bad");
    write_sliding_cache(dir / "neutral.obj", dir / "face.pc2", 3, 1.0);
    replay::write_obj(dir / "other.obj", test::ellipsoid_mesh(60, 80, 55, 8, 8));
    auto r = test::run_command(bin() + " render " + (dir / "face.pc2").string() + " --mesh " +
                               (dir / "other.obj").string() + " --out " + (dir / "x.mp4").string());
    EXPECT_EQ(r.exit_code, 2) << r.err;
    EXPECT_NE(r.err.find("vertices"), std::string::npos) << r.err;
    r = test::run_command(bin() + " render " + (dir / "face.pc2").string() + " --out " + (dir / "x.mp4").string());
    EXPECT_EQ(r.exit_code, 2) << r.err;
    EXPECT_NE(r.err.find("--mesh"), std::string::npos) << r.err;
}

// `view --feed … --session DIR --prompts FILE`: a recording session whose own engine drives
// the monitor, with its panel at the bottom of the window. Takes are started and stopped on
// stdin's Enter (as the panel's keys would) and `q` ends the session, which closes the
// window. Both takes hold the served frames exactly.
TEST(ViewCli, SessionPanelRecordsTheFeedTheMonitorShows) {
    MOFRAG_DISPLAY_OR_SKIP();
    auto dir = test::temp_dir("view_session");
    // Served from a C3D as a studio's take would be (the file's float32 values are the truth).
    replay::write_c3d(dir / "src.c3d", face_take(120, 480, 10, 470));
    const Take src = replay::read_c3d(dir / "src.c3d");
    capture::ServerOptions so;
    so.port = 0;
    so.loop = true;
    so.log = [](const std::string&) {};
    capture::ViconServer server(capture::take_script(src, "face"), so);
    server.start();
    Audio sound;
    sound.sample_rate = 16000;
    sound.channels = 1;
    for (int i = 0; i < 16000 * 8; ++i) sound.samples.push_back(0.2f * static_cast<float>(std::sin(2 * M_PI * 220 * i / 16000.0)));
    replay::write_wav(dir / "mic.wav", sound);
    test::write_file(dir / "p.txt", "she sells sea shells\nthe cat sat on the mat\n");
    const std::string out = (dir / "out").string(), err = (dir / "err").string();
    const std::string ready = "until grep -q 'prompt ' " + out + " 2>/dev/null; do sleep 0.05; done";
    const auto r = test::run_command("(" + ready + "; echo; sleep 1; echo; echo n; echo; sleep 1; echo q) | " + bin() +
                                     " view --feed 127.0.0.1:" + std::to_string(server.port()) + " --session " +
                                     (dir / "c").string() + " --prompts " + (dir / "p.txt").string() + " --audio-in " +
                                     (dir / "mic.wav").string() + " --no-label --size 1024x700 --screenshot " +
                                     (dir / "shot.png").string() + " --after-frames 40 --keep-open > " + out + " 2> " + err);
    server.stop();
    const std::string text = test::read_file(out), errors = test::read_file(err);
    ASSERT_EQ(r.exit_code, 0) << errors;
    EXPECT_NE(text.find("prompt 2/2: the cat sat on the mat"), std::string::npos) << text;
    EXPECT_NE(text.find("mofrag session: 2 take(s) written"), std::string::npos) << text;
    for (const char* name : {"p001_t1", "p002_t1"}) {
        SCOPED_TRACE(name);
        replay::C3dReadOptions ro;
        ro.warn = [](const std::string&) {};
        const Take got = replay::read_c3d(dir / "c" / (std::string(name) + ".c3d"), ro);
        ASSERT_GT(got.frame_count(), 10);
        // Every frame is the served take's next frame, exactly (the feed loops the take).
        std::int64_t k0 = -1;
        for (std::int64_t k = 0; k < src.frame_count() && k0 < 0; ++k)
            if (src.frames[static_cast<size_t>(k)].P == got.frames[0].P) k0 = k;
        ASSERT_GE(k0, 0) << "the first frame is no served frame";
        for (std::int64_t i = 0; i < got.frame_count(); ++i) {
            const MarkerFrame& s = src.frames[static_cast<size_t>((k0 + i) % src.frame_count())];
            const MarkerFrame& g = got.frames[static_cast<size_t>(i)];
            ASSERT_TRUE(s.state == g.state && s.P == g.P) << "frame " << i;
        }
        EXPECT_TRUE(fs::exists(dir / "c" / (std::string(name) + ".wav")));
    }
    // The monitor showed the face and, at the bottom between the side panels, the session panel.
    expect_face_screenshot(dir / "shot.png");
    viewer::Image im = load_png(dir / "shot.png");
    EXPECT_GT(test::grey_variance(im, 360, im.height - 70, im.width - 330, im.height - 12), 30.0) << "no session panel";
    if (const char* keep = std::getenv("MOFRAG_VIEWER_DUMP"))
        fs::copy_file(dir / "shot.png", fs::path(keep) / "view_session.png", fs::copy_options::overwrite_existing);
}
