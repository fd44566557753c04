// ALSA capture for real: ALSA's `file` plugin over the `null` PCM plays a raw file as the
// microphone (the test's own ALSA configuration, through ALSA_CONFIG_PATH); the samples
// captured must be the file's, in order, and the stamps must map samples to clock times
// and back. A PCM that does not exist is one error naming it.
#include <gtest/gtest.h>

#include <cstdlib>
#include <fstream>
#include <thread>

#include "capture/audio_capture.h"
#include "core/error.h"
#include "tests/support/test_support.h"

namespace mofrag::capture {
namespace {

// A known signal: a chirp plus a counter in the low bits, so a lost or repeated period shows.
std::vector<std::int16_t> known_signal(std::int64_t n) {
    std::vector<std::int16_t> s(static_cast<size_t>(n));
    for (std::int64_t i = 0; i < n; ++i) {
        const double t = static_cast<double>(i) / 16000.0;
        const double v = 12000.0 * std::sin(2 * M_PI * (200 + 400 * t) * t);
        s[static_cast<size_t>(i)] = static_cast<std::int16_t>((static_cast<int>(v) & ~0xff) | (i & 0xff));
    }
    return s;
}

// Writes the raw file and an ALSA configuration defining PCM `fakemic` that reads it.
void install_fake_mic(const std::vector<std::int16_t>& samples) {
    static const auto dir = test::temp_dir("alsa");
    const auto raw = dir / "mic.raw";
    std::ofstream(raw, std::ios::binary)
        .write(reinterpret_cast<const char*>(samples.data()), static_cast<std::streamsize>(samples.size() * 2));
    std::ofstream(dir / "asound.conf") << "pcm.fakemic {\n  type file\n  slave.pcm \"null\"\n  file \"/dev/null\"\n"
                                       << "  infile \"" << raw.string() << "\"\n  format \"raw\"\n}\n";
    setenv("ALSA_CONFIG_PATH", ("/usr/share/alsa/alsa.conf:" + (dir / "asound.conf").string()).c_str(), 1);
}

TEST(AudioCapture, FilePluginMicrophoneGivesTheFileSamplesExactly) {
    const std::int64_t n = 16000;  // one second at 16 kHz
    const auto truth = known_signal(n);
    install_fake_mic(truth);
    AudioCaptureOptions o;
    o.device = "fakemic";
    o.rate = 16000;
    SteadyClock clock;
    AudioCapture cap(o, &clock);
    cap.start();
    while (cap.frames() < n / 2 && cap.error().empty()) std::this_thread::sleep_for(std::chrono::milliseconds(10));
    cap.stop();
    ASSERT_EQ(cap.error(), "");
    const std::int64_t got = cap.frames();
    ASSERT_GE(got, n / 2);
    ASSERT_LE(got, n);
    const auto s = cap.samples(0, got);
    ASSERT_EQ(static_cast<std::int64_t>(s.size()), got);
    std::int64_t diff = 0;
    for (std::int64_t i = 0; i < got; ++i) diff += s[static_cast<size_t>(i)] != truth[static_cast<size_t>(i)];
    EXPECT_EQ(diff, 0) << "of " << got << " samples";
    EXPECT_EQ(cap.stats().overruns, 0);
    // A file-backed PCM delivers faster than real time: it is read at its nominal rate, so
    // the stamps are the start plus index / rate, and frame_at inverts time_of.
    EXPECT_TRUE(cap.stats().paced);
    for (std::int64_t i : {std::int64_t{0}, std::int64_t{1}, std::int64_t{159}, std::int64_t{160}, got / 2, got - 1}) {
        EXPECT_NEAR(cap.time_of(i), cap.start_time_s() + static_cast<double>(i) / 16000.0, 1e-9) << i;
        EXPECT_EQ(cap.frame_at(cap.time_of(i)), i);
    }
}

TEST(AudioCapture, MissingDeviceIsOneLineNamingIt) {
    install_fake_mic(known_signal(160));
    AudioCaptureOptions o;
    o.device = "no_such_microphone";
    try {
        AudioCapture cap(o);
        FAIL() << "opened a PCM that does not exist";
    } catch (const Error& e) {
        const std::string m = e.what();
        EXPECT_NE(m.find("audio device 'no_such_microphone'"), std::string::npos) << m;
        EXPECT_NE(m.find("cannot open"), std::string::npos) << m;
        EXPECT_EQ(m.find('\n'), std::string::npos) << m;
    }
}

TEST(AudioCapture, BadOptionsAreUsageErrors) {
    AudioCaptureOptions o;
    o.rate = 100;
    EXPECT_THROW(AudioCapture{o}, UsageError);
    o = {};
    o.device = "";
    EXPECT_THROW(AudioCapture{o}, UsageError);
}

}  // namespace
}  // namespace mofrag::capture
