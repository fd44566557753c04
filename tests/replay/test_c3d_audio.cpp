// Audio stored as C3D ANALOG channels at a whole multiple of the frame rate: the rate
// chosen, the samples written and read back (16-bit values exactly), inspect's counts.
#include <gtest/gtest.h>

#include "core/error.h"
#include "replay/c3d.h"
#include "tests/support/test_support.h"

namespace mofrag::replay {
namespace {

TEST(C3dAudio, AnalogRateIsAWholeMultipleOfTheFrameRate) {
    EXPECT_EQ(analog_rate_for_audio(48000, 120), 48000);  // 400 per frame
    EXPECT_EQ(analog_rate_for_audio(16000, 120), 48000);  // lcm: every audio sample kept
    EXPECT_EQ(analog_rate_for_audio(44100, 100), 44100);
    EXPECT_EQ(analog_rate_for_audio(44100, 120), 88200);  // lcm 88200 = 2 × 44100
    EXPECT_EQ(analog_rate_for_audio(44100, 7), 44100);     // 6300 × 7
    EXPECT_EQ(analog_rate_for_audio(11025, 128), 11136);   // lcm too large: 87 × 128
    EXPECT_EQ(analog_rate_for_audio(16000, 119.88), 0);    // not a whole number of Hz
    EXPECT_EQ(analog_rate_for_audio(0, 120), 0);
}

Take marker_take(std::int64_t frames) {
    Take t;
    t.layout = MarkerLayout::from_names({"A", "B"});
    t.rate_hz = 120;
    for (std::int64_t k = 0; k < frames; ++k) {
        MarkerFrame f(2);
        f.index = k + 1;
        f.set(0, Eigen::Vector3d(1, 2, static_cast<double>(k)));
        f.set(1, Eigen::Vector3d(-1, static_cast<double>(k), 3));
        t.frames.push_back(f);
    }
    return t;
}

TEST(C3dAudio, SixteenKilohertzAudioRoundTripsAt48kHz) {
    const std::int64_t frames = 60;  // 0.5 s at 120 Hz = 8000 samples at 16 kHz
    Audio a;
    a.sample_rate = 16000;
    for (int i = 0; i < 8000; ++i) a.samples.push_back(static_cast<float>(((i * 7919) % 65536) - 32768) / 32768.f);
    Take t = marker_take(frames);
    t.analog = audio_as_analog(a, t.rate_hz, frames);
    ASSERT_EQ(t.analog->rate_hz, 48000);
    ASSERT_EQ(t.analog->samples.rows(), frames * 400);
    const auto dir = test::temp_dir("c3daudio");
    write_c3d(dir / "a.c3d", t);
    C3dInfo info;
    const Take r = read_c3d_info(dir / "a.c3d", {}, &info);
    EXPECT_EQ(info.analog_channels, 1);
    EXPECT_EQ(info.analog_ratio, 400);
    ASSERT_TRUE(r.analog);
    const auto back = analog_audio(*r.analog);
    ASSERT_TRUE(back);
    EXPECT_EQ(back->sample_rate, 48000);
    ASSERT_EQ(back->samples.size(), static_cast<size_t>(frames * 400));
    // Every third analog sample is an audio sample, bit for bit; between them, the line.
    for (int i = 0; i < 8000; ++i) {
        ASSERT_EQ(back->samples[static_cast<size_t>(3 * i)], a.samples[static_cast<size_t>(i)]) << i;
        if (i + 1 < 8000) {
            const double mid = a.samples[static_cast<size_t>(i)] +
                               (a.samples[static_cast<size_t>(i + 1)] - a.samples[static_cast<size_t>(i)]) / 3.0;
            ASSERT_NEAR(back->samples[static_cast<size_t>(3 * i + 1)], mid, 1e-6) << i;
        }
    }
    for (std::int64_t k = 0; k < frames; ++k)
        ASSERT_EQ(r.frames[static_cast<size_t>(k)].P, t.frames[static_cast<size_t>(k)].P);
}

TEST(C3dAudio, AudioShorterThanTheTakeIsPaddedWithSilence) {
    Audio a;
    a.sample_rate = 48000;
    a.samples.assign(1000, 0.25f);
    const AnalogData d = audio_as_analog(a, 120, 10);  // 4000 samples
    ASSERT_EQ(d.samples.rows(), 4000);
    EXPECT_EQ(d.samples(999, 0), 0.25);
    EXPECT_EQ(d.samples(1000, 0), 0.0);
    EXPECT_EQ(d.samples(3999, 0), 0.0);
}

TEST(C3dAudio, AFractionalFrameRateIsAUsageError) {
    Audio a;
    a.samples.assign(100, 0.f);
    EXPECT_THROW(audio_as_analog(a, 59.94, 2), UsageError);
}

}  // namespace
}  // namespace mofrag::replay
