// `mofrag session` as a real process against real components: a built-in take (simulated
// by `mofrag simulate`) served by `mofrag serve` over loopback TCP, its WAV played as the
// microphone through ALSA's `file` plugin, the session driven from a pipe. Every written
// take is checked against the source: markers identical, audio identical after the
// measured offset, offset error within one mocap frame. Also the session's errors (no feed,
// missing device, missing / empty prompts, a feed that ends mid-take, a full disk) and
// resume / retake (a take is never overwritten).
#include <signal.h>
#include <sys/wait.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <thread>

#include "replay/video_table.h"
#include "replay/c3d.h"
#include "replay/wav.h"
#include "tests/support/test_support.h"

namespace mofrag {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

struct Source {
    fs::path dir, c3d, wav, mic_conf;
    Take take;
    std::vector<std::int16_t> pcm;  // the WAV's samples
    int rate = 0;
};

const Source& source() {
    static const Source s = [] {
        Source s;
        s.dir = test::temp_dir("session_src");
        test::write_file(s.dir / "text.txt", "the quick brown fox jumps over the lazy dog by the river\n");
        const auto r = test::run_command(test::mofrag_binary().string() + " simulate --out " + (s.dir / "actor").string() +
                                         " --text " + (s.dir / "text.txt").string() + " --seed 7");
        EXPECT_EQ(r.exit_code, 0) << r.err;
        s.c3d = s.dir / "actor" / "take_001.c3d";
        s.wav = s.dir / "actor" / "take_001.wav";
        replay::C3dReadOptions ro;
        ro.warn = [](const std::string&) {};
        s.take = replay::read_c3d(s.c3d, ro);
        const Audio a = replay::read_wav(s.wav);
        s.rate = a.sample_rate;
        for (float v : a.samples) s.pcm.push_back(static_cast<std::int16_t>(std::lrint(v * 32768.f)));
        // The microphone: the WAV's samples, raw, behind ALSA's file plugin.
        std::ofstream(s.dir / "mic.raw", std::ios::binary)
            .write(reinterpret_cast<const char*>(s.pcm.data()), static_cast<std::streamsize>(s.pcm.size() * 2));
        s.mic_conf = s.dir / "asound.conf";
        std::ofstream(s.mic_conf) << "pcm.fakemic {\n  type file\n  slave.pcm \"null\"\n  file \"/dev/null\"\n  infile \""
                                  << (s.dir / "mic.raw").string() << "\"\n  format \"raw\"\n}\n";
        return s;
    }();
    return s;
}

using Server = test::ServedTake;

// Runs `command` with `script` (shell commands printing its input lines) on its stdin. In
// the script, READY waits until the session shows its first prompt (the feed is up), so the
// pauses between the lines are the takes' lengths however long the start took.
test::CommandResult piped(const std::string& script, const std::string& command) {
    const auto dir = test::temp_dir("session_io");
    const std::string out = (dir / "out").string(), err = (dir / "err").string();
    std::string s = script;
    const std::string wait = "until cat " + out + " " + err + " 2>/dev/null | grep -q 'prompt '; do sleep 0.05; done";
    for (auto at = s.find("READY"); at != std::string::npos; at = s.find("READY")) s.replace(at, 5, wait);
    test::CommandResult r;
    r.exit_code = test::run_command("(" + s + ") | " + command + " > " + out + " 2> " + err).exit_code;
    r.out = test::read_file(out);
    r.err = test::read_file(err);
    return r;
}

// `mofrag session ARGS` driven by `script` (see piped).
test::CommandResult session(const std::string& script, const std::string& args, const std::string& env = "") {
    return piped(script, env + " " + test::mofrag_binary().string() + " session " + args);
}

std::string mic_env() { return "ALSA_CONFIG_PATH=/usr/share/alsa/alsa.conf:" + source().mic_conf.string(); }

// The source row whose markers equal frame f exactly, or -1.
std::int64_t source_row(const Take& src, const MarkerFrame& f) {
    for (std::int64_t k = 0; k < src.frame_count(); ++k) {
        const MarkerFrame& s = src.frames[static_cast<size_t>(k)];
        if (s.state == f.state && s.P == f.P) return k;
    }
    return -1;
}

TEST(Session, ServedTakeAndItsWavAsMicrophoneGiveIdenticalMarkersAndAudioAtTheMeasuredOffset) {
    const Source& src = source();
    ASSERT_EQ(src.rate, 16000);
    ASSERT_EQ(src.take.rate_hz, 120);
    Server server(src.c3d);
    ASSERT_GT(server.port, 0);
    const auto dir = test::temp_dir("session_ok");
    test::write_file(dir / "prompts.txt", "the cat sat on the mat\n# a comment\n\na big red boat\nshe sells sea shells\n");
    const std::string drive = "READY; echo; sleep 0.6; echo; echo n; echo; sleep 0.6; echo; echo n; echo; sleep 0.6; echo; echo q";
    const auto r = session(drive,
                           "--no-label --feed " + server.feed() + " --corpus " + (dir / "c").string() + " --prompts " +
                               (dir / "prompts.txt").string() + " --audio-device fakemic --audio-rate 16000 --json",
                           mic_env());
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const json j = json::parse(r.out);
    ASSERT_EQ(j["takes"].size(), 3u) << r.out;
    EXPECT_TRUE(j["finished"].get<bool>());
    EXPECT_NE(r.err.find("prompt 2/3: a big red boat"), std::string::npos) << r.err;
    const double frame_s = 1.0 / 120;
    double worst = 0;
    std::int64_t compared = 0;
    std::int64_t previous_end = -1;  // source row after the previous take's last frame
    for (const auto& t : j["takes"]) {
        const std::string name = t["name"];
        SCOPED_TRACE(name);
        const fs::path c3d = dir / "c" / (name + ".c3d");
        replay::C3dInfo info;
        replay::C3dReadOptions ro;
        ro.warn = [](const std::string&) {};
        const Take got = replay::read_c3d_info(c3d, ro, &info);
        ASSERT_GT(got.frame_count(), 30);
        EXPECT_FALSE(t["feed_dropped"].get<bool>());
        // Markers: every frame is the served take's next row, exactly.
        const std::int64_t k0 = source_row(src.take, got.frames[0]);
        ASSERT_GE(k0, 0) << "first frame is no source frame";
        // A take's pre-roll never reaches back into the take before it.
        EXPECT_GE(k0, previous_end) << "the take overlaps the one before it";
        previous_end = k0 + got.frame_count();
        EXPECT_GE(t["pre_roll_s"].get<double>(), 0.0);
        EXPECT_LE(t["pre_roll_s"].get<double>(), 0.5 + frame_s);
        for (std::int64_t i = 0; i < got.frame_count(); ++i) {
            const MarkerFrame& s = src.take.frames[static_cast<size_t>(k0 + i)];
            const MarkerFrame& g = got.frames[static_cast<size_t>(i)];
            ASSERT_TRUE(s.state == g.state && s.P == g.P) << "frame " << i;
        }
        // Audio: NAME.wav is a run of the source's samples; where it starts gives the true
        // offset between the first audio sample and the first frame.
        const Audio wav = replay::read_wav(dir / "c" / (name + ".wav"));
        ASSERT_EQ(wav.sample_rate, 16000);
        std::vector<std::int16_t> w;
        for (float v : wav.samples) w.push_back(static_cast<std::int16_t>(std::lrint(v * 32768.f)));
        ASSERT_EQ(static_cast<std::int64_t>(w.size()), t["audio_samples"].get<std::int64_t>());
        ASSERT_EQ(static_cast<std::int64_t>(w.size()), std::llround(got.frame_count() * 16000.0 / 120));
        const double measured = t["audio_offset_s"];
        // Where the source's sample at the measured offset is, and search ± 2 frames for
        // the exact match.
        const auto expect_j = static_cast<std::int64_t>(std::llround((static_cast<double>(k0) / 120 + measured) * 16000));
        std::int64_t j0 = -1;
        for (std::int64_t d = 0; d <= 2 * 16000 / 120 && j0 < 0; ++d)
            for (std::int64_t jj : {expect_j - d, expect_j + d}) {
                if (jj < 0 || jj + static_cast<std::int64_t>(w.size()) > static_cast<std::int64_t>(src.pcm.size())) continue;
                if (std::equal(w.begin(), w.end(), src.pcm.begin() + jj)) {
                    j0 = jj;
                    break;
                }
            }
        ASSERT_GE(j0, 0) << "the take's audio is no run of the source's samples within 2 frames of the measured offset";
        const double truth = static_cast<double>(j0) / 16000 - static_cast<double>(k0) / 120;
        const double err = std::abs(measured - truth);
        std::printf("%s: %lld frames from source frame %lld, %zu samples from source sample %lld: offset measured "
                    "%.3f ms, true %.3f ms\n",
                    name.c_str(), static_cast<long long>(got.frame_count()), static_cast<long long>(k0), w.size(),
                    static_cast<long long>(j0), measured * 1e3, truth * 1e3);
        EXPECT_LE(err, frame_s) << "measured " << measured << " s, true " << truth << " s";
        worst = std::max(worst, err);
        compared += static_cast<std::int64_t>(w.size());
        // The C3D holds the same audio as an ANALOG channel at 48 kHz (400 per frame):
        // every third sample is a WAV sample.
        EXPECT_EQ(info.analog_ratio, 400);
        ASSERT_TRUE(got.analog);
        const auto a = replay::analog_audio(*got.analog);
        ASSERT_TRUE(a);
        ASSERT_EQ(static_cast<std::int64_t>(a->samples.size()), got.frame_count() * 400);
        // (When the take's frames do not hold a whole number of WAV samples, the channel's last
        // samples lie past the WAV's end: they are silence.)
        for (size_t i = 0; 3 * i < a->samples.size(); ++i) {
            if (i < w.size()) ASSERT_EQ(std::lrint(a->samples[3 * i] * 32768.f), w[i]) << i;
            else ASSERT_EQ(a->samples[3 * i], 0.f) << i;
        }
        const auto ins = test::run_command(test::mofrag_binary().string() + " inspect " + c3d.string() + " --json");
        ASSERT_EQ(ins.exit_code, 0) << ins.err;
        const json ij = json::parse(ins.out);
        EXPECT_EQ(ij["analog_count"], 1);
        EXPECT_EQ(ij["analog_rate"], 48000.0);
        // The sidecar.
        const json side = json::parse(test::read_file(dir / "c" / (name + ".take.json")));
        EXPECT_EQ(side["text"], t["text"]);
        EXPECT_EQ(side["frames"], got.frame_count());
    }
    std::printf("session: 3 takes, %lld audio samples compared, worst offset error %.3f ms (limit %.3f ms)\n",
                static_cast<long long>(compared), worst * 1e3, frame_s * 1e3);
    RecordProperty("worst_offset_error_ms", std::to_string(worst * 1e3));
    RecordProperty("audio_samples_compared", std::to_string(compared));
}

TEST(Session, VoiceActivityStartsAndStopsATake) {
    const Source& src = source();
    // A rehearsal recording with known voice: 0.5 s of silence, 1 s of the source's speech
    // (from 1 s in), 2.4 s of silence.
    Audio rehearsal;
    rehearsal.sample_rate = 16000;
    rehearsal.samples.assign(8000, 0.f);
    for (std::int64_t i = 16000; i < 32000; ++i)
        rehearsal.samples.push_back(static_cast<float>(src.pcm[static_cast<size_t>(i)]) / 32768.f);
    rehearsal.samples.resize(rehearsal.samples.size() + 38400, 0.f);
    double speech_energy = 0;
    for (float v : rehearsal.samples) speech_energy += static_cast<double>(v) * v;
    const auto dir = test::temp_dir("session_vad");
    replay::write_wav(dir / "rehearsal.wav", rehearsal);
    test::write_file(dir / "p.txt", "only\nsecond\n");
    Server server(src.c3d);
    ASSERT_GT(server.port, 0);
    const auto r = session("READY; sleep 3.4; echo q", "--no-label --feed " + server.feed() + " --corpus " + (dir / "c").string() +
                                                    " --prompts " + (dir / "p.txt").string() + " --audio-in " +
                                                    (dir / "rehearsal.wav").string() + " --vad --pre-roll 0.2 --json");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const json j = json::parse(r.out);
    ASSERT_EQ(j["takes"].size(), 1u) << r.out;
    const auto& t = j["takes"][0];
    EXPECT_FALSE(t["feed_dropped"].get<bool>());
    // Voice from 0.5 s to 1.5 s; the take begins 0.2 s before its onset and stops after 0.6 s
    // of silence: 0.2 + 1 + 0.6 s, give or take the 20 ms windows and the polling.
    const double len = t["audio_samples"].get<double>() / 16000;
    EXPECT_GT(len, 1.65) << len;
    EXPECT_LT(len, 2.0) << len;
    EXPECT_NEAR(t["pre_roll_s"].get<double>(), 0.2, 0.03) << t.dump();
    // The whole speech is in the take, after 0.2 s of the silence before it.
    const Audio got = replay::read_wav(dir / "c" / "p001_t1.wav");
    double energy = 0;
    size_t first_voice = got.samples.size();
    for (size_t i = 0; i < got.samples.size(); ++i) {
        energy += static_cast<double>(got.samples[i]) * got.samples[i];
        if (got.samples[i] != 0.f && first_voice == got.samples.size()) first_voice = i;
    }
    EXPECT_NEAR(energy, speech_energy, 1e-3 * speech_energy);
    EXPECT_NEAR(static_cast<double>(first_voice) / 16000, 0.2, 0.03);
}

TEST(Session, WithoutPreRollAVoiceStartLosesTheSpeechThatSetItOff) {
    const Source& src = source();
    Audio rehearsal;
    rehearsal.sample_rate = 16000;
    rehearsal.samples.assign(8000, 0.f);
    double speech_energy = 0;
    for (std::int64_t i = 16000; i < 32000; ++i) {
        rehearsal.samples.push_back(static_cast<float>(src.pcm[static_cast<size_t>(i)]) / 32768.f);
        speech_energy += static_cast<double>(rehearsal.samples.back()) * rehearsal.samples.back();
    }
    rehearsal.samples.resize(rehearsal.samples.size() + 38400, 0.f);
    const auto dir = test::temp_dir("session_vad0");
    replay::write_wav(dir / "rehearsal.wav", rehearsal);
    test::write_file(dir / "p.txt", "only\n");
    Server server(src.c3d);
    ASSERT_GT(server.port, 0);
    const auto r = session("READY; sleep 3.4; echo q", "--no-label --feed " + server.feed() + " --corpus " + (dir / "c").string() +
                                                    " --prompts " + (dir / "p.txt").string() + " --audio-in " +
                                                    (dir / "rehearsal.wav").string() + " --vad --pre-roll 0 --json");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const json j = json::parse(r.out);
    ASSERT_EQ(j["takes"].size(), 1u) << r.out;
    EXPECT_EQ(j["takes"][0]["pre_roll_s"].get<double>(), 0.0);
    // It starts inside the speech (after ≥ 0.1 s of it): the first 20 ms are voiced, and
    // some of the speech is missing.
    const Audio got = replay::read_wav(dir / "c" / "p001_t1.wav");
    double head = 0, energy = 0;
    for (size_t i = 0; i < got.samples.size(); ++i) {
        energy += static_cast<double>(got.samples[i]) * got.samples[i];
        if (i < 320) head += static_cast<double>(got.samples[i]) * got.samples[i];
    }
    EXPECT_GT(head, 0);
    EXPECT_LT(energy, 0.995 * speech_energy);
}

TEST(Session, MissingAudioDeviceIsOneLineNamingIt) {
    const auto dir = test::temp_dir("session_nodev");
    test::write_file(dir / "p.txt", "hello\n");
    const auto r = session("echo q", "--feed 127.0.0.1:1 --corpus " + (dir / "c").string() + " --prompts " +
                                         (dir / "p.txt").string() + " --audio-device no_such_mic", mic_env());
    EXPECT_EQ(r.exit_code, 1);
    EXPECT_NE(r.err.find("mofrag: audio device 'no_such_mic': cannot open"), std::string::npos) << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
}

TEST(Session, NoFeedIsOneLine) {
    const auto dir = test::temp_dir("session_nofeed");
    test::write_file(dir / "p.txt", "hello\n");
    const auto r = session("echo q", "--feed 127.0.0.1:1 --corpus " + (dir / "c").string() + " --prompts " +
                                         (dir / "p.txt").string() + " --audio-in " + source().wav.string() +
                                         " --feed-timeout 1");
    EXPECT_EQ(r.exit_code, 1);
    EXPECT_NE(r.err.find("mofrag: no feed at 127.0.0.1:1"), std::string::npos) << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
}

TEST(Session, MissingOrEmptyPromptsAreOneLine) {
    const auto dir = test::temp_dir("session_prompts");
    test::write_file(dir / "empty.txt", "\n# only a comment\n  \n");
    const std::string common = "--feed 127.0.0.1:1 --corpus " + (dir / "c").string() + " --audio-in " + source().wav.string();
    auto r = session("echo q", common + " --prompts " + (dir / "missing.txt").string());
    EXPECT_EQ(r.exit_code, 1);
    EXPECT_NE(r.err.find("missing.txt"), std::string::npos) << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    r = session("echo q", common + " --prompts " + (dir / "empty.txt").string());
    EXPECT_EQ(r.exit_code, 1);
    EXPECT_NE(r.err.find("empty.txt: no prompts"), std::string::npos) << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
}

TEST(Session, PromptsThatAreNotUtf8NameTheLineAndLeaveNoFolder) {
    const auto dir = test::temp_dir("session_prompts_utf8");
    test::write_file(dir / "latin1.txt", "the cat sat\ncaf\xe9 au lait\n");
    const std::string common = "--feed 127.0.0.1:1 --audio-in " + source().wav.string();
    auto r = session("echo q", common + " --corpus " + (dir / "c").string() + " --prompts " + (dir / "latin1.txt").string());
    EXPECT_EQ(r.exit_code, 1) << r.err;
    EXPECT_EQ(r.err.rfind("mofrag: " + (dir / "latin1.txt").string() + ": ", 0), 0u) << r.err;
    EXPECT_NE(r.err.find("line 2"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("not UTF-8"), std::string::npos) << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    EXPECT_FALSE(fs::exists(dir / "c")) << "a bad prompts file leaves no session folder";
    // A byte-order mark is no part of the first prompt.
    test::write_file(dir / "bom.txt", "\xef\xbb\xbfthe cat sat\n" + std::string(2001, 'a') + "\n");
    r = session("echo q", common + " --corpus " + (dir / "c2").string() + " --prompts " + (dir / "bom.txt").string());
    EXPECT_EQ(r.exit_code, 1) << r.err;
    EXPECT_NE(r.err.find("line 2"), std::string::npos) << "the over-long prompt is refused, not the BOM line: " << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
}

// A served take that runs out during a take: the server closes the connection after its last
// frame. The take keeps every frame sent and says the feed ended; the feed did not drop.
TEST(Session, ServedTakeEndingMidTakeSaysTheFeedEnded) {
    const Source& src = source();
    Server server(src.c3d);  // not looping: the feed ends after 3.975 s
    ASSERT_GT(server.port, 0);
    const auto dir = test::temp_dir("session_drop");
    test::write_file(dir / "p.txt", "a long one\nanother\n");
    const auto r = session("READY; echo; sleep 5; echo; echo q",
                           "--no-label --feed " + server.feed() + " --corpus " + (dir / "c").string() + " --prompts " +
                               (dir / "p.txt").string() + " --audio-in " + src.wav.string() + " --json");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const json j = json::parse(r.out);
    ASSERT_EQ(j["takes"].size(), 1u);
    const auto& t = j["takes"][0];
    EXPECT_TRUE(t.value("feed_ended", false));
    EXPECT_FALSE(t["feed_dropped"].get<bool>());
    // Every frame the feed sent after the take started is in it (the take is not lost).
    EXPECT_GT(t["frames"].get<std::int64_t>(), 300);
    EXPECT_LE(t["frames"].get<std::int64_t>(), src.take.frame_count());
    const json side = json::parse(test::read_file(dir / "c" / "p001_t1.take.json"));
    EXPECT_TRUE(side.value("feed_ended", false));
    EXPECT_FALSE(side["feed_dropped"].get<bool>());
    EXPECT_NE(r.err.find("the feed " + server.feed() + " ended during take p001_t1"), std::string::npos) << r.err;
    EXPECT_EQ(r.err.find("dropped"), std::string::npos) << r.err;
}

// A server that stops sending mid-take with its connection open (frozen) is a stall: the
// feed dropped, it did not end.
TEST(Session, FeedStallingMidTakeIsADrop) {
    const Source& src = source();
    Server server(src.c3d);
    ASSERT_GT(server.port, 0);
    const auto dir = test::temp_dir("session_stall");
    test::write_file(dir / "p.txt", "a stalled one\nanother\n");
    const std::string pid = std::to_string(server.pid);
    const auto r = session("READY; echo; sleep 0.8; kill -STOP " + pid + "; sleep 1.2; kill -CONT " + pid + "; sleep 0.5; echo; echo q",
                           "--no-label --feed " + server.feed() + " --corpus " + (dir / "c").string() + " --prompts " +
                               (dir / "p.txt").string() + " --audio-in " + src.wav.string() + " --json");
    ::kill(server.pid, SIGCONT);
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const json j = json::parse(r.out);
    ASSERT_EQ(j["takes"].size(), 1u);
    const auto& t = j["takes"][0];
    EXPECT_TRUE(t["feed_dropped"].get<bool>());
    EXPECT_FALSE(t.value("feed_ended", false));
    EXPECT_NE(r.err.find("dropped during take p001_t1"), std::string::npos) << r.err;
    EXPECT_EQ(r.err.find("ended during take"), std::string::npos) << r.err;
}

TEST(Session, FullDiskFailsTheTakeWithOneLineAndKeepsEarlierTakes) {
    const Source& src = source();
    Server server(src.c3d);
    ASSERT_GT(server.port, 0);
    const auto dir = test::temp_dir("session_full");
    test::write_file(dir / "p.txt", "short\nlong\n");
    // A file-size limit of 600 blocks (300 KiB in 512-byte blocks, 600 KiB in 1024-byte
    // ones): the first take (about 0.25 s, ~0.1 MB of C3D) fits, the second (about 2.5 s,
    // ~0.8 MB) does not.
    const auto r = piped("READY; echo; sleep 0.25; echo; echo n; echo; sleep 2.5; echo; echo q",
                         "(ulimit -f 600; exec " + test::mofrag_binary().string() + " session --no-label --feed " + server.feed() +
                             " --corpus " + (dir / "c").string() + " --prompts " + (dir / "p.txt").string() +
                             " --audio-in " + src.wav.string() + ")");
    EXPECT_EQ(r.exit_code, 1) << r.out << r.err;
    EXPECT_NE(r.err.find("p002_t1.c3d"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("File too large"), std::string::npos) << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    // The earlier take is whole; the failed one left nothing behind; the state says so.
    replay::C3dReadOptions ro;
    ro.warn = [](const std::string&) {};
    const Take first = replay::read_c3d(dir / "c" / "p001_t1.c3d", ro);
    EXPECT_GT(first.frame_count(), 10);
    EXPECT_TRUE(fs::exists(dir / "c" / "p001_t1.wav"));
    EXPECT_FALSE(fs::exists(dir / "c" / "p002_t1.c3d"));
    EXPECT_FALSE(fs::exists(dir / "c" / "p002_t1.wav"));
    const json state = json::parse(test::read_file(dir / "c" / "session.json"));
    EXPECT_EQ(state["prompts"][0]["status"], "recorded");
    EXPECT_EQ(state["prompts"][1]["status"], "pending");
}

TEST(Session, ResumesWhereItStoppedAndNeverOverwritesATake) {
    const Source& src = source();
    const auto dir = test::temp_dir("session_resume");
    test::write_file(dir / "p.txt", "first\nsecond\nthird\n");
    const std::string args = "--corpus " + (dir / "c").string() + " --prompts " + (dir / "p.txt").string() +
                             " --audio-in " + src.wav.string() + " --json";
    {
        Server server(src.c3d);
        // A take of prompt 1, a retake of it, then quit.
        const auto r = session("READY; echo; sleep 0.3; echo; echo r; sleep 0.3; echo; echo q",
                               "--no-label --feed " + server.feed() + " " + args);
        ASSERT_EQ(r.exit_code, 0) << r.err;
        const json j = json::parse(r.out);
        ASSERT_EQ(j["takes"].size(), 2u);
        EXPECT_EQ(j["takes"][0]["name"], "p001_t1");
        EXPECT_EQ(j["takes"][1]["name"], "p001_t2");
        EXPECT_EQ(j["retaken"], json::array({"p001_t1"}));
        EXPECT_FALSE(j["finished"].get<bool>());
    }
    const std::string first_c3d = test::read_file(dir / "c" / "p001_t1.c3d");
    ASSERT_FALSE(first_c3d.empty());
    {
        Server server(src.c3d);
        // Resumed at prompt 2 (prompt 1 has its take): record it, skip prompt 3.
        const auto r = session("READY; echo; sleep 0.3; echo; echo n; echo s", "--no-label --feed " + server.feed() + " " + args);
        ASSERT_EQ(r.exit_code, 0) << r.err;
        const json j = json::parse(r.out);
        EXPECT_TRUE(j["resumed"].get<bool>());
        EXPECT_EQ(j["resumed_at"], 1);
        ASSERT_EQ(j["takes"].size(), 1u);
        EXPECT_EQ(j["takes"][0]["name"], "p002_t1");
        EXPECT_TRUE(j["finished"].get<bool>());
        EXPECT_EQ(j["skipped"], 1);
    }
    // The retaken take is still there, unchanged, and marked.
    EXPECT_EQ(test::read_file(dir / "c" / "p001_t1.c3d"), first_c3d);
    const json old = json::parse(test::read_file(dir / "c" / "p001_t1.take.json"));
    EXPECT_TRUE(old["retaken"].get<bool>());
    EXPECT_EQ(old["retaken_by"], "p001_t2");
    const json state = json::parse(test::read_file(dir / "c" / "session.json"));
    EXPECT_EQ(state["prompts"][0]["takes"], json::array({"p001_t1", "p001_t2"}));
    EXPECT_EQ(state["prompts"][2]["status"], "skipped");
    // A third run has nothing left to do.
    Server server(src.c3d);
    const auto r = session("echo q", "--no-label --feed " + server.feed() + " " + args);
    EXPECT_EQ(r.exit_code, 0) << r.err;
}

}  // namespace
}  // namespace mofrag

namespace mofrag {
namespace {

// The whole corpus-extension loop: a take recorded in a session is labelled from its audio
// as it is written (NAME.TextGrid + NAME.label.json, from the prompt) and, accepted on the
// key, added to a corpus whose units.mfdb grows by that take.
TEST(Session, TakesAreLabelledAndAnAcceptedTakeJoinsTheCorpus) {
    const Source& src = source();
    const auto dir = test::temp_dir("session_corpus");
    const std::string bin = test::mofrag_binary().string();
    const auto sim = test::run_command(bin + " simulate --out " + (dir / "corpus").string() + " --sentences 10 --seed 3");
    ASSERT_EQ(sim.exit_code, 0) << sim.err;
    const auto build = test::run_command(bin + " corpus build " + (dir / "corpus").string() + " --source clean");
    ASSERT_EQ(build.exit_code, 0) << build.err;
    const auto before = test::run_command(bin + " corpus info " + (dir / "corpus").string() + " --json");
    ASSERT_EQ(before.exit_code, 0) << before.err;
    Server server(src.c3d, "--loop");
    ASSERT_GT(server.port, 0);
    test::write_file(dir / "p.txt", "the quick brown fox jumps over the lazy dog by the river\n");
    const auto r = session("READY; echo; sleep 3.6; echo; sleep 0.2; echo a; echo q",
                           "--feed " + server.feed() + " --corpus " + (dir / "takes").string() + " --prompts " +
                               (dir / "p.txt").string() + " --audio-in " + src.wav.string() + " --add-to " +
                               (dir / "corpus").string() + " --json");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const json j = json::parse(r.out);
    ASSERT_EQ(j["takes"].size(), 1u) << r.out;
    const std::string name = j["takes"][0]["name"];
    // Labelled: the label file and a TextGrid whose words are the prompt's.
    const json label = json::parse(test::read_file(dir / "takes" / (name + ".label.json")));
    EXPECT_EQ(label["text"], "the quick brown fox jumps over the lazy dog by the river");
    const std::string grid = test::read_file(dir / "takes" / (name + ".TextGrid"));
    for (const char* w : {"\"quick\"", "\"fox\"", "\"lazy\""}) EXPECT_NE(grid.find(w), std::string::npos) << w;
    const bool said = r.err.find("labelled " + name + ": score") != std::string::npos ||
                      r.err.find("take " + name + " FLAGGED (score") != std::string::npos;
    EXPECT_TRUE(said) << r.err;
    EXPECT_EQ(j["labelled"], 1) << r.out;
    EXPECT_EQ(j["added"], 1) << r.out;
    // Accepted into the corpus: the take is there under its name and the database has it.
    EXPECT_NE(r.err.find("corpus: " + name + " added"), std::string::npos) << r.err;
    EXPECT_TRUE(fs::exists(dir / "corpus" / (name + ".c3d")));
    EXPECT_TRUE(fs::exists(dir / "corpus" / (name + ".TextGrid")));
    const auto after = test::run_command(bin + " corpus info " + (dir / "corpus").string() + " --json");
    ASSERT_EQ(after.exit_code, 0) << after.err;
    const json jb = json::parse(before.out), ja = json::parse(after.out);
    EXPECT_EQ(ja["takes"].get<int>(), jb["takes"].get<int>() + 1) << after.out;
    const json state = json::parse(test::read_file(dir / "takes" / "session.json"));
    EXPECT_EQ(state["prompts"][0]["accepted"], name);
}

// --strict: a take whose sound is not its prompt is flagged, and the session then exits 1 so a
// script can stop on it; the summary is still printed and the take and its labels are kept.
TEST(Session, StrictExitsOneWhenATakeIsFlagged) {
    const Source& src = source();
    const auto dir = test::temp_dir("session_strict");
    Server server(src.c3d, "--loop");
    ASSERT_GT(server.port, 0);
    // The recording says "the quick brown fox …"; the prompt is another sentence.
    test::write_file(dir / "p.txt", "seven purple umbrellas were standing in the hall\n");
    const auto r = session("READY; echo; sleep 3.6; echo; sleep 0.2; echo q",
                           "--feed " + server.feed() + " --corpus " + (dir / "takes").string() + " --prompts " +
                               (dir / "p.txt").string() + " --audio-in " + src.wav.string() + " --json --strict");
    EXPECT_EQ(r.exit_code, 1) << r.err;
    EXPECT_NE(r.err.find("flagged as not matching their prompt (--strict"), std::string::npos) << r.err;
    const json j = json::parse(r.out);
    ASSERT_EQ(j["takes"].size(), 1u) << r.out;
    EXPECT_EQ(j["flagged"], 1) << r.out;
    const std::string name = j["takes"][0]["name"];
    EXPECT_TRUE(fs::exists(dir / "takes" / (name + ".c3d")));
    EXPECT_TRUE(fs::exists(dir / "takes" / (name + ".label.json")));
}

}  // namespace
}  // namespace mofrag

namespace mofrag {
namespace {

// A mark during a take (the `m` key, or a pedal mapped to `mark`) is a C3D event "Mark" at
// its time in the take and is listed in the sidecar.
TEST(Session, MarksGoIntoTheTakeAsC3dEvents) {
    const Source& src = source();
    Server server(src.c3d, "--loop");
    ASSERT_GT(server.port, 0);
    const auto dir = test::temp_dir("session_marks");
    test::write_file(dir / "p.txt", "one prompt\n");
    const auto r = session("READY; echo; sleep 0.5; echo m; sleep 0.5; echo; echo q",
                           "--no-label --feed " + server.feed() + " --corpus " + (dir / "c").string() + " --prompts " +
                               (dir / "p.txt").string() + " --audio-in " + src.wav.string() + " --json");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const json j = json::parse(r.out);
    ASSERT_EQ(j["takes"].size(), 1u);
    const std::string name = j["takes"][0]["name"];
    replay::C3dReadOptions ro;
    ro.warn = [](const std::string&) {};
    const Take t = replay::read_c3d(dir / "c" / (name + ".c3d"), ro);
    ASSERT_EQ(t.events.size(), 1u);
    EXPECT_EQ(t.events[0].label, "Mark");
    // Typed 0.5 s after the take started (the pipe's sleep): within 0.2 s of that.
    EXPECT_NEAR(t.events[0].time_s, 0.5, 0.2);
    const json side = json::parse(test::read_file(dir / "c" / (name + ".take.json")));
    ASSERT_EQ(side["marks_s"].size(), 1u);
    EXPECT_NEAR(side["marks_s"][0].get<double>(), t.events[0].time_s, 1e-3);
}

// --trigger with no such device fails at once, before the feed is reached, with one line
// naming the device and the reason; nothing is recorded without it.
TEST(Session, TriggerWithoutItsDeviceFailsAtOnceAndRecordsNothing) {
    const auto dir = test::temp_dir("session_trigger");
    test::write_file(dir / "p.txt", "one prompt\n");
    const std::string base = "--feed 127.0.0.1:9 --corpus " + (dir / "c").string() + " --prompts " + (dir / "p.txt").string() +
                             " --audio-in " + source().wav.string();
    const auto r = session("echo q", base + " --trigger 0c45:7403");
    EXPECT_EQ(r.exit_code, 1) << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    EXPECT_NE(r.err.find("trigger 0c45:7403"), std::string::npos) << r.err;
    const bool reason = r.err.find("no such USB device") != std::string::npos || r.err.find("no USB on this machine") != std::string::npos;
    EXPECT_TRUE(reason) << r.err;
    EXPECT_EQ(r.err.find("no feed"), std::string::npos) << "the feed was tried first: " << r.err;
    EXPECT_FALSE(fs::exists(dir / "c" / "session.json"));
    const auto bad = session("echo q", base + " --trigger pedal");
    EXPECT_EQ(bad.exit_code, 2) << bad.err;
    EXPECT_NE(bad.err.find("VID:PID"), std::string::npos) << bad.err;
}

}  // namespace
}  // namespace mofrag

namespace mofrag {
namespace {

// Labelling runs beside the session: the next take starts and stops on the operator's keys
// while the last one is aligned (aligning takes a second or more), and every take is
// labelled by the end.
TEST(Session, LabellingDoesNotHoldTheNextTake) {
    const Source& src = source();
    Server server(src.c3d, "--loop");
    ASSERT_GT(server.port, 0);
    const auto dir = test::temp_dir("session_label_thread");
    test::write_file(dir / "p.txt", "the quick brown fox jumps over the lazy dog\nthe cat sat on the mat\n");
    // Take 1 is 3 s; take 2 starts at once and lasts 1.5 s, while take 1 is being labelled.
    const auto r = session("READY; echo; sleep 3; echo; echo n; echo; sleep 1.5; echo; echo q",
                           "--feed " + server.feed() + " --corpus " + (dir / "c").string() + " --prompts " +
                               (dir / "p.txt").string() + " --audio-in " + src.wav.string() + " --json");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const json j = json::parse(r.out);
    ASSERT_EQ(j["takes"].size(), 2u) << r.out;
    // Take 2 holds the time between its keys (1.5 s at 120 Hz), not what labelling left of it.
    const auto frames2 = j["takes"][1]["frames"].get<std::int64_t>();
    EXPECT_GE(frames2, 120) << "take 2 was cut short: the session waited for take 1's label";
    EXPECT_LE(frames2, 240);
    EXPECT_EQ(j["labelled"], 2) << r.err;
    for (const auto& t : j["takes"]) {
        const std::string name = t["name"];
        EXPECT_TRUE(fs::exists(dir / "c" / (name + ".label.json"))) << name;
    }
}

}  // namespace
}  // namespace mofrag

namespace mofrag {
namespace {

// --video: each take records the reference video with it (a clip played as the camera, on
// the session's clock): NAME.mp4 and NAME.video.json, whose rows map every video frame to
// the mocap frame of its time in the take. A camera that is not there fails at once and
// nothing is recorded.
TEST(Session, ReferenceVideoIsRecordedWithEachTake) {
    const Source& src = source();
    Server server(src.c3d, "--loop");
    ASSERT_GT(server.port, 0);
    const auto dir = test::temp_dir("session_video");
    const auto clip = dir / "clip.mp4";
    const auto ff = test::run_command("ffmpeg -nostdin -loglevel error -y -f lavfi -i testsrc=size=320x240:rate=30 -t 8 "
                                      "-pix_fmt yuv420p " + clip.string());
    ASSERT_EQ(ff.exit_code, 0) << ff.err;
    test::write_file(dir / "p.txt", "she sells sea shells\nthe cat sat on the mat\n");
    const auto r = session("READY; echo; sleep 1.5; echo; echo n; echo; sleep 1; echo; echo q",
                           "--no-label --feed " + server.feed() + " --corpus " + (dir / "c").string() + " --prompts " +
                               (dir / "p.txt").string() + " --audio-in " + src.wav.string() + " --video " + clip.string() +
                               " --json");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const json j = json::parse(r.out);
    ASSERT_EQ(j["takes"].size(), 2u) << r.out;
    EXPECT_EQ(r.err.find("video"), std::string::npos) << r.err;
    for (const auto& t : j["takes"]) {
        const std::string name = t["name"];
        SCOPED_TRACE(name);
        const auto frames = t["frames"].get<std::int64_t>();
        ASSERT_TRUE(fs::exists(dir / "c" / (name + ".video.json"))) << r.err;
        const VideoTable table = replay::read_video_table(dir / "c" / (name + ".video.json"));
        EXPECT_EQ(table.video, dir / "c" / (name + ".mp4"));
        EXPECT_EQ(table.mocap_rate_hz, 120);
        ASSERT_EQ(static_cast<std::int64_t>(table.frames.size()), table.frames_written);
        ASSERT_EQ(table.frames_written, t["video_frames"].get<std::int64_t>());
        // About a frame of video per 4 mocap frames (30 Hz against 120 Hz).
        EXPECT_NEAR(static_cast<double>(table.frames_written), frames / 4.0, frames / 16.0 + 3);
        // Rows: increasing times from the take's start, each at the mocap frame of its time.
        EXPECT_GE(table.frames.front().time_s, -0.1);
        EXPECT_LE(table.frames.front().time_s, 0.1);
        for (size_t i = 0; i < table.frames.size(); ++i) {
            const auto& row = table.frames[i];
            EXPECT_EQ(row.video_frame, static_cast<std::int64_t>(i));
            if (i > 0) {
                EXPECT_GT(row.time_s, table.frames[i - 1].time_s);
            }
            const std::int64_t want = std::clamp<std::int64_t>(1 + std::llround(row.time_s * 120), 1, frames);
            EXPECT_EQ(row.mocap_frame, want) << "row " << i;
        }
        EXPECT_LE(table.frames.back().time_s, frames / 120.0 + 0.1);
        // The video file holds those frames.
        const auto probe = test::run_command("ffprobe -v error -count_frames -select_streams v:0 -show_entries "
                                             "stream=nb_read_frames -of csv=p=0 " + (dir / "c" / (name + ".mp4")).string());
        ASSERT_EQ(probe.exit_code, 0) << probe.err;
        EXPECT_EQ(std::stoll(probe.out), table.frames_written);
        const json side = json::parse(test::read_file(dir / "c" / (name + ".take.json")));
        EXPECT_EQ(side["video"]["frames"], table.frames_written);
    }
    // No such camera: one line naming it, before the feed, and no folder.
    const auto bad = session("echo q", "--no-label --feed 127.0.0.1:9 --corpus " + (dir / "none").string() + " --prompts " +
                                           (dir / "p.txt").string() + " --audio-in " + src.wav.string() + " --video /dev/video99");
    EXPECT_EQ(bad.exit_code, 1) << bad.err;
    EXPECT_EQ(std::count(bad.err.begin(), bad.err.end(), '\n'), 1) << bad.err;
    EXPECT_NE(bad.err.find("/dev/video99"), std::string::npos) << bad.err;
    EXPECT_FALSE(fs::exists(dir / "none"));
}

}  // namespace
}  // namespace mofrag

namespace mofrag {
namespace {

// `mofrag session ARGS` in the background, driven by `script` (READY as in piped): its pid
// (for kill -9), the files its stdout and stderr go to, and the file its exit code goes to.
struct Background {
    int pid = -1;
    fs::path out, err, rc;
};

Background start_session(const std::string& script, const std::string& args, const std::string& env = "") {
    const auto dir = test::temp_dir("session_bg");
    Background b{-1, dir / "out", dir / "err", dir / "rc"};
    std::string s = script;
    const std::string wait =
        "until cat " + b.out.string() + " " + b.err.string() + " 2>/dev/null | grep -q 'prompt '; do sleep 0.05; done";
    for (auto at = s.find("READY"); at != std::string::npos; at = s.find("READY")) s.replace(at, 5, wait);
    const fs::path pid = dir / "pid";
    // `sh -c 'echo $$ …; exec …'`: the pid written is the session's own.
    const std::string session = "sh -c 'echo $$ > " + pid.string() + "; exec env " + env + " " +
                                test::mofrag_binary().string() + " session " + args + "'";
    test::run_command("{ (" + s + ") | " + session + " > " + b.out.string() + " 2> " + b.err.string() + "; echo $? > " +
                      b.rc.string() + "; } < /dev/null > /dev/null 2>&1 &");
    for (int i = 0; i < 200 && b.pid <= 0; ++i) {
        b.pid = std::atoi(test::read_file(pid).c_str());
        if (b.pid <= 0) std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    return b;
}

// Waits until `file` holds `text` (polled every 10 ms); false after timeout_s.
bool wait_for_text(const fs::path& file, const std::string& text, double timeout_s) {
    const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    while (std::chrono::steady_clock::now() < until) {
        if (test::read_file(file).find(text) != std::string::npos) return true;
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    return false;
}

// The exit code of a background session, or -1 if it did not end within timeout_s.
int wait_session(const Background& b, double timeout_s) {
    if (!wait_for_text(b.rc, "\n", timeout_s)) return -1;
    return std::atoi(test::read_file(b.rc).c_str());
}

// kill -9, and wait until the process is gone (its files and locks closed by the kernel).
void kill9(const Background& b) {
    ASSERT_GT(b.pid, 0);
    ::kill(b.pid, SIGKILL);
    wait_session(b, 10);
}

// The frames of `got` that are source rows from `k0` on, in order (the source looping).
std::int64_t matching_run(const Take& src, const Take& got, std::int64_t from, std::int64_t k0) {
    std::int64_t n = 0;
    for (std::int64_t i = from; i < got.frame_count(); ++i, ++n) {
        const MarkerFrame& s = src.frames[static_cast<size_t>((k0 + n) % src.frame_count())];
        const MarkerFrame& g = got.frames[static_cast<size_t>(i)];
        if (!(s.state == g.state && s.P == g.P)) break;
    }
    return n;
}

bool all_occluded(const MarkerFrame& f) {
    return std::all_of(f.state.begin(), f.state.end(), [](SampleState s) { return s == SampleState::Occluded; });
}

// Frames of `got` that are source row k0 + i (the source looping) or, for a frame number never
// received, occluded; returns how many are source rows, or -1 if any frame is neither.
std::int64_t rows_in_order(const Take& src, const Take& got, std::int64_t k0) {
    std::int64_t rows = 0;
    for (std::int64_t i = 0; i < got.frame_count(); ++i) {
        const MarkerFrame& s = src.frames[static_cast<size_t>((k0 + i) % src.frame_count())];
        const MarkerFrame& g = got.frames[static_cast<size_t>(i)];
        if (s.state == g.state && s.P == g.P) ++rows;
        else if (!all_occluded(g)) return -1;
    }
    return rows;
}

std::vector<std::int16_t> pcm_of(const Audio& a) {
    std::vector<std::int16_t> w;
    for (float v : a.samples) w.push_back(static_cast<std::int16_t>(std::lrint(v * 32768.f)));
    return w;
}

// True if `w` is a run of `src`'s samples.
bool is_run_of(const std::vector<std::int16_t>& w, const std::vector<std::int16_t>& src) {
    return !w.empty() && std::search(src.begin(), src.end(), w.begin(), w.end()) != src.end();
}

// An --audio-in recording with no samples is a bad file: exit 1, one line naming it (not a
// usage error).
TEST(Session, EmptyAudioInIsABadFileNamedInOneLine) {
    const auto dir = test::temp_dir("session_emptywav");
    Audio none;
    none.sample_rate = 16000;
    replay::write_wav(dir / "empty.wav", none);
    test::write_file(dir / "p.txt", "hello\n");
    const auto r = session("echo q", "--no-label --feed 127.0.0.1:1 --corpus " + (dir / "c").string() + " --prompts " +
                                         (dir / "p.txt").string() + " --audio-in " + (dir / "empty.wav").string());
    EXPECT_EQ(r.exit_code, 1) << r.err;
    EXPECT_NE(r.err.find("mofrag: " + (dir / "empty.wav").string() + ": "), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("empty"), std::string::npos) << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
}

// A second session on a folder another session is writing is refused with one line; the
// first records its take as if alone.
TEST(Session, ASecondSessionOnTheSameFolderIsRefusedAndTheFirstIsUnharmed) {
    const Source& src = source();
    Server server(src.c3d, "--loop");
    ASSERT_GT(server.port, 0);
    const auto dir = test::temp_dir("session_lock");
    test::write_file(dir / "p.txt", "first prompt\nsecond prompt\n");
    const std::string args = "--no-label --corpus " + (dir / "c").string() + " --prompts " + (dir / "p.txt").string() +
                             " --audio-in " + src.wav.string() + " --json";
    const Background first = start_session("READY; echo; sleep 6; echo; echo q", "--feed " + server.feed() + " " + args);
    ASSERT_TRUE(wait_for_text(first.err, "recording", 15)) << test::read_file(first.err);
    Server other(src.c3d, "--loop");
    const auto second = session("echo; sleep 0.3; echo; echo q", "--feed " + other.feed() + " " + args);
    EXPECT_EQ(second.exit_code, 1) << second.err;
    EXPECT_EQ(std::count(second.err.begin(), second.err.end(), '\n'), 1) << second.err;
    EXPECT_NE(second.err.find("being written by another mofrag process"), std::string::npos) << second.err;
    EXPECT_NE(second.err.find((dir / "c").string()), std::string::npos) << second.err;
    ASSERT_FALSE(fs::exists(first.rc)) << "the first session ended before the second began: the case is not the one tested";
    ASSERT_EQ(wait_session(first, 30), 0) << test::read_file(first.err);
    const json j = json::parse(test::read_file(first.out));
    ASSERT_EQ(j["takes"].size(), 1u);
    EXPECT_EQ(j["takes"][0]["name"], "p001_t1");
    // About 6 s of frames (and the pre-roll), source rows in order.
    replay::C3dReadOptions ro;
    ro.warn = [](const std::string&) {};
    const Take got = replay::read_c3d(dir / "c" / "p001_t1.c3d", ro);
    EXPECT_GT(got.frame_count(), 600);
    const std::int64_t k0 = source_row(src.take, got.frames[0]);
    ASSERT_GE(k0, 0);
    EXPECT_GT(rows_in_order(src.take, got, k0), got.frame_count() * 9 / 10);
    EXPECT_FALSE(fs::exists(dir / "c" / "p001_t2.c3d"));
    const json state = json::parse(test::read_file(dir / "c" / "session.json"));
    EXPECT_EQ(state["prompts"][0]["takes"], json::array({"p001_t1"}));
}

// --audio-in shorter than the take: the WAV holds what there was, the take is marked
// audio_short (sidecar, --json) and a warning says by how much.
TEST(Session, AudioInShorterThanTheTakeIsMarkedAndWarned) {
    const Source& src = source();
    const auto dir = test::temp_dir("session_shortwav");
    Audio one;  // 1 s of the source's sound
    one.sample_rate = 16000;
    for (std::int64_t i = 0; i < 16000; ++i) one.samples.push_back(static_cast<float>(src.pcm[static_cast<size_t>(i)]) / 32768.f);
    replay::write_wav(dir / "one.wav", one);
    test::write_file(dir / "p.txt", "a long prompt\nanother\n");
    Server server(src.c3d, "--loop");
    ASSERT_GT(server.port, 0);
    const auto r = session("READY; echo; sleep 1.8; echo; echo q",
                           "--no-label --feed " + server.feed() + " --corpus " + (dir / "c").string() + " --prompts " +
                               (dir / "p.txt").string() + " --audio-in " + (dir / "one.wav").string() + " --json");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const json j = json::parse(r.out);
    ASSERT_EQ(j["takes"].size(), 1u);
    const auto& t = j["takes"][0];
    const auto frames = t["frames"].get<std::int64_t>();
    EXPECT_GT(frames, 200);
    // The take is ≥ 1.8 s; the sound ends 1 s after the feed's first frame.
    const std::int64_t expected = std::llround(frames * 16000.0 / 120);
    EXPECT_EQ(t["audio_expected"].get<std::int64_t>(), expected);
    EXPECT_LT(t["audio_samples"].get<std::int64_t>(), expected - 16000 / 2);
    EXPECT_TRUE(t["audio_short"].get<bool>()) << t.dump();
    EXPECT_EQ(j["audio_short"], 1);
    const json side = json::parse(test::read_file(dir / "c" / "p001_t1.take.json"));
    EXPECT_TRUE(side["audio_short"].get<bool>());
    EXPECT_EQ(side["audio_samples"], t["audio_samples"]);
    const Audio wav = replay::read_wav(dir / "c" / "p001_t1.wav");
    EXPECT_EQ(static_cast<std::int64_t>(wav.samples.size()), t["audio_samples"].get<std::int64_t>());
    EXPECT_TRUE(is_run_of(pcm_of(wav), pcm_of(one)));
    EXPECT_NE(r.err.find("mofrag: warning: take p001_t1: the sound ends "), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("marked audio_short"), std::string::npos) << r.err;
}

// A server restarted on the same port mid-take: the take goes on as `record`'s does — the
// first server's frames, the outage as occluded frames, then the restarted server's frames
// from its frame 0 — with the sound over all of it, and is marked feed_dropped.
TEST(Session, FeedRestartedMidTakeContinuesTheTakeAfterTheOutage) {
    const Source& src = source();
    const auto dir = test::temp_dir("session_restart");
    Audio longer;  // 12 s: the source's sound three times
    longer.sample_rate = 16000;
    for (int rep = 0; rep < 3; ++rep)
        for (std::int16_t v : src.pcm) longer.samples.push_back(static_cast<float>(v) / 32768.f);
    replay::write_wav(dir / "long.wav", longer);
    test::write_file(dir / "p.txt", "across a restart\nanother\n");
    Server a(src.c3d);
    ASSERT_GT(a.port, 0);
    const std::string bin = test::mofrag_binary().string();
    const fs::path b_log = dir / "serve_b.log", b_pid = dir / "serve_b.pid";
    // Server A stops 1.2 s into the take; server B is started on its port 0.4 s later and
    // serves the take from its frame 0 again; the take stops 3 s after B is up.
    const std::string script = "READY; echo; sleep 1.2; kill " + std::to_string(a.pid) + "; sleep 0.4; " + bin + " serve " +
                               src.c3d.string() + " --port " + std::to_string(a.port) + " --wait-client > " +
                               b_log.string() + " 2>&1 & echo $! > " + b_pid.string() + "; until grep -q 127.0.0.1: " + b_log.string() +
                               "; do sleep 0.05; done; sleep 3; echo; echo q";
    const auto r = session(script, "--no-label --feed " + a.feed() + " --corpus " + (dir / "c").string() + " --prompts " +
                                       (dir / "p.txt").string() + " --audio-in " + (dir / "long.wav").string() + " --json");
    const int pid_b = std::atoi(test::read_file(b_pid).c_str());
    if (pid_b > 0) ::kill(pid_b, SIGTERM);
    ASSERT_EQ(r.exit_code, 0) << r.err;
    ASSERT_NE(test::read_file(b_log).find("127.0.0.1:"), std::string::npos) << test::read_file(b_log);
    const json j = json::parse(r.out);
    ASSERT_EQ(j["takes"].size(), 1u) << r.out;
    const auto& t = j["takes"][0];
    EXPECT_TRUE(t["feed_dropped"].get<bool>());
    EXPECT_FALSE(t.value("feed_ended", false)) << "the feed came back: it dropped, it did not end";
    replay::C3dReadOptions ro;
    ro.warn = [](const std::string&) {};
    const Take got = replay::read_c3d(dir / "c" / "p001_t1.c3d", ro);
    ASSERT_EQ(got.frame_count(), t["frames"].get<std::int64_t>());
    // Server A's frames: source rows from k0 on.
    const std::int64_t k0 = source_row(src.take, got.frames[0]);
    ASSERT_GE(k0, 0);
    const std::int64_t n1 = matching_run(src.take, got, 0, k0);
    EXPECT_GT(n1, 120) << "server A's part of the take";
    // The outage: occluded frames.
    std::int64_t at = n1, outage = 0;
    while (at < got.frame_count() && all_occluded(got.frames[static_cast<size_t>(at)])) ++at, ++outage;
    EXPECT_GE(outage, 1) << "the outage must be marked";
    // Server B's frames: source rows 0, 1, 2, … to the take's end.
    const std::int64_t n2 = matching_run(src.take, got, at, 0);
    std::printf("restart: %lld frames of server A, %lld outage frames, %lld of server B\n", static_cast<long long>(n1),
                static_cast<long long>(outage), static_cast<long long>(n2));
    EXPECT_GT(n2, 30) << "server B's frames are missing";
    EXPECT_EQ(at + n2, got.frame_count());
    EXPECT_EQ(t["received"].get<std::int64_t>(), n1 + n2);
    // The sound covers the whole take, both sides of the outage.
    EXPECT_EQ(t["audio_samples"].get<std::int64_t>(), std::llround(got.frame_count() * 16000.0 / 120));
    EXPECT_FALSE(t["audio_short"].get<bool>());
    const Audio wav = replay::read_wav(dir / "c" / "p001_t1.wav");
    EXPECT_EQ(static_cast<std::int64_t>(wav.samples.size()), t["audio_samples"].get<std::int64_t>());
    EXPECT_TRUE(is_run_of(pcm_of(wav), pcm_of(longer)));
}

// kill -9 mid-take: what the session had written as it recorded is on disk (markers and
// sound, all but the last moments); the next run recovers it (a whole C3D, the WAV's header
// set from its length even when a crash left it claiming no data), keeps it marked partial
// under its prompt, and the prompt stays pending.
TEST(Session, KilledMidTakeLeavesThePartialTakeWhichResumeRecovers) {
    const Source& src = source();
    Server server(src.c3d, "--loop");
    ASSERT_GT(server.port, 0);
    const auto dir = test::temp_dir("session_kill_mid");
    test::write_file(dir / "p.txt", "cut short\nanother\n");
    const std::string args = "--no-label --corpus " + (dir / "c").string() + " --prompts " + (dir / "p.txt").string() +
                             " --audio-in " + src.wav.string() + " --json";
    const Background b = start_session("READY; echo; sleep 20", "--feed " + server.feed() + " " + args);
    ASSERT_TRUE(wait_for_text(b.err, "recording", 15)) << test::read_file(b.err);
    std::this_thread::sleep_for(std::chrono::milliseconds(2000));
    kill9(b);
    const fs::path c3d = dir / "c" / "p001_t1.c3d", wav = dir / "c" / "p001_t1.wav";
    ASSERT_TRUE(fs::exists(c3d)) << "nothing of the take is on disk";
    ASSERT_TRUE(fs::exists(wav)) << "none of the take's sound is on disk";
    // A crash between a write and its header update: the header claims no data.
    {
        const std::string bytes = test::read_file(wav);
        const auto data = bytes.find("data");
        ASSERT_NE(data, std::string::npos);
        ASSERT_GT(bytes.size(), data + 8 + 16000 * 2) << "less than a second of sound on disk";
        std::fstream f(wav, std::ios::in | std::ios::out | std::ios::binary);
        const char zero[4] = {0, 0, 0, 0};
        f.seekp(static_cast<std::streamoff>(data + 4));
        f.write(zero, 4);
    }
    Server again(src.c3d, "--loop");
    const auto r = session("echo q", "--feed " + again.feed() + " " + args);
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_NE(r.err.find("take p001_t1 was cut short"), std::string::npos) << r.err;
    const json j = json::parse(r.out);
    EXPECT_EQ(j["recovered"], json::array({"p001_t1"}));
    // Markers: 2 s were recorded (and the pre-roll); at most the last second is lost.
    replay::C3dReadOptions strict;
    strict.strict = true;
    const Take got = replay::read_c3d(c3d, strict);
    EXPECT_GE(got.frame_count(), 120) << "more than a second lost";
    const std::int64_t k0 = source_row(src.take, got.frames[0]);
    ASSERT_GE(k0, 0);
    EXPECT_GT(rows_in_order(src.take, got, k0), got.frame_count() * 9 / 10);
    // Sound: readable again, a run of the source's samples, at least a second of it.
    const Audio a = replay::read_wav(wav);
    EXPECT_GE(static_cast<std::int64_t>(a.samples.size()), 16000);
    EXPECT_TRUE(is_run_of(pcm_of(a), src.pcm));
    const json side = json::parse(test::read_file(dir / "c" / "p001_t1.take.json"));
    EXPECT_TRUE(side["partial"].get<bool>());
    EXPECT_TRUE(side["recovered"].get<bool>());
    EXPECT_EQ(side["frames"], got.frame_count());
    EXPECT_EQ(side["audio_samples"].get<std::int64_t>(), static_cast<std::int64_t>(a.samples.size()));
    const json state = json::parse(test::read_file(dir / "c" / "session.json"));
    EXPECT_EQ(state["prompts"][0]["takes"], json::array({"p001_t1"}));
    EXPECT_EQ(state["prompts"][0]["status"], "pending");
}

// kill -9 right after a take was written, before its labels were: the next run labels it.
TEST(Session, KilledRightAfterATakeTheNextRunLabelsIt) {
    const Source& src = source();
    Server server(src.c3d, "--loop");
    ASSERT_GT(server.port, 0);
    const auto dir = test::temp_dir("session_kill_after");
    test::write_file(dir / "p.txt", "the quick brown fox jumps over the lazy dog\nthe cat sat on the mat\n");
    const std::string args = "--corpus " + (dir / "c").string() + " --prompts " + (dir / "p.txt").string() +
                             " --audio-in " + src.wav.string() + " --json";
    const Background b = start_session("READY; echo; sleep 2.5; echo; sleep 20", "--feed " + server.feed() + " " + args);
    ASSERT_TRUE(wait_for_text(b.err, "wrote p001_t1", 20)) << test::read_file(b.err);
    kill9(b);
    const fs::path label = dir / "c" / "p001_t1.label.json";
    ASSERT_TRUE(fs::exists(dir / "c" / "p001_t1.wav"));
    ASSERT_FALSE(fs::exists(label)) << "labelled before the kill: the case is not the one tested";
    Server again(src.c3d, "--loop");
    const auto r = session("echo q", "--feed " + again.feed() + " " + args);
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_EQ(json::parse(r.out)["labelled"], 1) << r.out;
    ASSERT_TRUE(fs::exists(label)) << r.err;
    EXPECT_EQ(json::parse(test::read_file(label))["text"], "the quick brown fox jumps over the lazy dog");
    EXPECT_TRUE(fs::exists(dir / "c" / "p001_t1.TextGrid"));
}

}  // namespace
}  // namespace mofrag
