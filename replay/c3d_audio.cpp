// Audio stored as C3D ANALOG channels beside the points, at a whole multiple of the frame rate.
#include <algorithm>
#include <cmath>
#include <numeric>

#include "core/error.h"
#include "replay/c3d.h"

namespace mofrag::replay {

int analog_rate_for_audio(int audio_rate, double point_rate_hz) {
    if (audio_rate <= 0 || !(point_rate_hz > 0) || point_rate_hz != std::round(point_rate_hz)) return 0;
    const auto point = static_cast<std::int64_t>(point_rate_hz);
    const std::int64_t lcm = std::lcm(static_cast<std::int64_t>(audio_rate), point);
    if (lcm <= 4 * static_cast<std::int64_t>(audio_rate) && lcm / point <= 65535) return static_cast<int>(lcm);
    const std::int64_t up = (audio_rate + point - 1) / point * point;
    return up / point <= 65535 ? static_cast<int>(up) : 0;
}

AnalogData audio_as_analog(const Audio& audio, double point_rate_hz, std::int64_t frames) {
    const int rate = analog_rate_for_audio(audio.sample_rate, point_rate_hz);
    if (rate <= 0 || audio.channels <= 0)
        throw UsageError("audio at " + std::to_string(audio.sample_rate) + " Hz cannot be stored beside points at " +
                         std::to_string(point_rate_hz) + " Hz (the frame rate must be a whole number of Hz)");
    const auto ratio = static_cast<std::int64_t>(std::llround(rate / point_rate_hz));
    const int ch = audio.channels;
    const auto n = static_cast<std::int64_t>(audio.samples.size() / static_cast<size_t>(ch));
    AnalogData a;
    a.rate_hz = rate;
    for (int c = 0; c < ch; ++c) {
        a.labels.push_back(c == 0 ? "Audio" : "Audio" + std::to_string(c + 1));
        a.units.push_back("PCM");
        a.scale.push_back(1.0 / 32768.0);
        a.offset.push_back(0);
    }
    a.samples.setZero(static_cast<Eigen::Index>(std::max<std::int64_t>(frames, 0) * ratio), ch);
    const bool whole = rate % audio.sample_rate == 0;
    const std::int64_t step = whole ? rate / audio.sample_rate : 0;
    for (Eigen::Index i = 0; i < a.samples.rows(); ++i) {
        // Position in audio samples; exact integer arithmetic when the rates divide.
        std::int64_t j = 0;
        double f = 0;
        if (whole) {
            j = i / step;
            f = static_cast<double>(i % step) / static_cast<double>(step);
        } else {
            const double x = static_cast<double>(i) * audio.sample_rate / rate;
            j = static_cast<std::int64_t>(x);
            f = x - static_cast<double>(j);
        }
        if (j >= n) break;
        for (int c = 0; c < ch; ++c) {
            const double s0 = audio.samples[static_cast<size_t>(j * ch + c)];
            const double s1 = j + 1 < n ? audio.samples[static_cast<size_t>((j + 1) * ch + c)] : 0.0;
            a.samples(i, c) = f == 0 ? s0 : s0 + (s1 - s0) * f;
        }
    }
    return a;
}

std::optional<Audio> analog_audio(const AnalogData& analog) {
    std::vector<int> cols;
    for (size_t c = 0; c < analog.labels.size() && c < static_cast<size_t>(analog.samples.cols()); ++c)
        if (analog.labels[c].rfind("Audio", 0) == 0) cols.push_back(static_cast<int>(c));
    if (cols.empty() || !(analog.rate_hz > 0)) return std::nullopt;
    Audio a;
    a.sample_rate = static_cast<int>(std::lround(analog.rate_hz));
    a.channels = static_cast<int>(cols.size());
    a.samples.reserve(static_cast<size_t>(analog.samples.rows()) * cols.size());
    for (Eigen::Index i = 0; i < analog.samples.rows(); ++i)
        for (int c : cols) a.samples.push_back(static_cast<float>(analog.samples(i, c)));
    return a;
}

}  // namespace mofrag::replay
