// The audio player against ALSA's "null" PCM (part of alsa-lib: accepts any format and
// needs no sound card), so these run on any machine. Waits are bounded hang guards, not
// timing assertions.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <thread>

#include "core/error.h"
#include "viewer/audio_player.h"

using namespace mofrag;
using namespace mofrag::viewer;

namespace {

Audio tone(double seconds, int rate = 16000, int channels = 1) {
    Audio a;
    a.sample_rate = rate;
    a.channels = channels;
    a.samples.resize(static_cast<size_t>(std::lround(seconds * rate)) * static_cast<size_t>(channels));
    for (size_t i = 0; i < a.samples.size(); ++i) a.samples[i] = 0.25f * static_cast<float>(std::sin(0.07 * static_cast<double>(i)));
    return a;
}

AudioOptions null_device() {
    AudioOptions o;
    o.device = "null";
    o.latency_s = 0.05;
    return o;
}

// Polls until `done` or `limit` of wall time has passed; returns done().
template <class F>
bool wait_for(F done, double limit_s = 10) {
    const auto t0 = std::chrono::steady_clock::now();
    while (!done()) {
        if (std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() > limit_s) return false;
        std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    return true;
}

}  // namespace

TEST(AudioPlayer, PlaysAClipToTheEndOnTheNullDevice) {
    const double seconds = 0.6;
    AudioPlayer p(tone(seconds), null_device());
    EXPECT_EQ(p.device(), "null");
    EXPECT_DOUBLE_EQ(p.duration_s(), seconds);  // 9600 samples at 16 kHz
    EXPECT_FALSE(p.playing());
    EXPECT_DOUBLE_EQ(p.position_s(), 0.0);
    p.set_playing(true);
    double last = 0;
    bool monotonic = true;
    ASSERT_TRUE(wait_for([&] {
        double t = p.position_s();
        monotonic = monotonic && t >= last;
        last = t;
        return p.finished();
    })) << "clock stuck at " << p.position_s() << " s";
    EXPECT_TRUE(monotonic);
    EXPECT_GE(p.position_s(), seconds);
    // Every sample of the clip went to the device (the writer runs a little ahead of the
    // clock; it starts where the clock is when it wakes, a little after the press, later
    // on a busy machine).
    ASSERT_TRUE(wait_for([&] { return p.written_s() >= seconds - 0.05; }, 2)) << p.written_s();
    EXPECT_LE(p.written_s(), seconds + 1e-6);
    EXPECT_GE(p.device_frames(), static_cast<std::int64_t>(seconds * 16000));
    EXPECT_EQ(p.recoveries(), 0);
}

TEST(AudioPlayer, PauseHoldsTheClockAndSeekMovesIt) {
    AudioPlayer p(tone(2.0, 22050, 2), null_device());
    p.seek(1.25);
    EXPECT_DOUBLE_EQ(p.position_s(), 1.25);  // paused: the clock stays where it was put
    std::this_thread::sleep_for(std::chrono::milliseconds(30));
    EXPECT_DOUBLE_EQ(p.position_s(), 1.25);
    const auto before = p.device_frames();
    EXPECT_EQ(before, 0);  // nothing is written while paused
    p.set_playing(true);
    ASSERT_TRUE(wait_for([&] { return p.position_s() > 1.30; }));
    p.set_playing(false);
    const double held = p.position_s();
    EXPECT_GT(held, 1.25);
    std::this_thread::sleep_for(std::chrono::milliseconds(30));
    EXPECT_DOUBLE_EQ(p.position_s(), held);
    EXPECT_GT(p.device_frames(), 0);
    // Seeking back while playing restarts from there and plays to the end.
    p.set_playing(true);
    p.seek(1.8);
    EXPECT_GE(p.position_s(), 1.8);
    EXPECT_LT(p.position_s(), 1.9);
    ASSERT_TRUE(wait_for([&] { return p.finished(); }));
    p.seek(-3);
    EXPECT_LT(p.position_s(), 0.1);  // negative seeks clamp to the start
    EXPECT_FALSE(p.finished());
}

TEST(AudioPlayer, DoubleSpeedWritesHalfTheDeviceFrames) {
    // 1 s of source at 2× is 0.5 s of sound: about 8000 device frames at 16 kHz, plus the
    // writer's lead over the clock when the end is seen.
    AudioPlayer p(tone(1.0), null_device());
    p.set_speed(2.0);
    p.set_playing(true);
    ASSERT_TRUE(wait_for([&] { return p.finished(); }));
    p.set_playing(false);
    ASSERT_TRUE(wait_for([&] { return p.written_s() >= 1.0 - 0.05; }, 2)) << p.written_s();
    const double lead_frames = (0.05 + 0.1) * 16000;  // latency + generous poll slack
    EXPECT_GE(p.device_frames(), 8000 - 2);
    EXPECT_LE(p.device_frames(), 8000 + static_cast<std::int64_t>(lead_frames));
}

TEST(AudioPlayer, BadDeviceIsOneClearError) {
    AudioOptions o;
    o.device = "no_such_pcm_device";
    try {
        AudioPlayer p(tone(0.1), o);
        FAIL() << "opened a device that does not exist";
    } catch (const UsageError&) {
        FAIL() << "a missing device is not a usage error";
    } catch (const Error& e) {
        const std::string m = e.what();
        EXPECT_NE(m.find("no_such_pcm_device"), std::string::npos) << m;
        EXPECT_EQ(m.find('\n'), std::string::npos) << m;
    }
}

TEST(AudioPlayer, BadOptionsAndEmptyClipsAreUsageErrors) {
    AudioOptions o = null_device();
    o.latency_s = 0;
    EXPECT_THROW(AudioPlayer(tone(0.1), o), UsageError);
    EXPECT_THROW(AudioPlayer(Audio{}, null_device()), UsageError);
    Audio odd = tone(0.1, 16000, 2);
    odd.samples.pop_back();
    EXPECT_THROW(AudioPlayer(odd, null_device()), UsageError);
}
