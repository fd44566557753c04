#include "replay/wav.h"

#include <sndfile.h>

#include <algorithm>
#include <cmath>

#include "core/error.h"

namespace mofrag::replay {

namespace {

struct SndFile {
    SNDFILE* f = nullptr;
    ~SndFile() {
        if (f) sf_close(f);
    }
};

}  // namespace

Audio read_wav(const std::filesystem::path& path) {
    if (!std::filesystem::exists(path)) throw IoError(path, "no such file");
    SF_INFO info{};
    SndFile file;
    file.f = sf_open(path.c_str(), SFM_READ, &info);
    if (!file.f) throw FormatError(path, std::string("not a readable audio file: ") + sf_strerror(nullptr));
    if (info.channels <= 0 || info.samplerate <= 0 || info.frames < 0)
        throw FormatError(path, "bad audio header: " + std::to_string(info.channels) + " channels at " +
                                    std::to_string(info.samplerate) + " Hz");
    // Bound the allocation by what the file can hold (libsndfile reports frames from the header).
    const auto bytes = std::filesystem::file_size(path);
    const auto frames = static_cast<std::uint64_t>(info.frames);
    if (frames > bytes * 8 / static_cast<std::uint64_t>(info.channels) + 1)
        throw FormatError(path, "header claims " + std::to_string(info.frames) + " frames, more than the file holds");
    Audio a;
    a.sample_rate = info.samplerate;
    a.channels = info.channels;
    a.samples.resize(static_cast<size_t>(frames) * static_cast<size_t>(info.channels));
    const sf_count_t got = sf_readf_float(file.f, a.samples.data(), static_cast<sf_count_t>(frames));
    if (got < 0) throw FormatError(path, std::string("read failed: ") + sf_strerror(file.f));
    a.samples.resize(static_cast<size_t>(got) * static_cast<size_t>(info.channels));
    return a;
}

void write_wav(const std::filesystem::path& path, const Audio& audio) {
    if (audio.sample_rate <= 0 || audio.channels <= 0)
        throw Error("write_wav " + path.string() + ": bad format " + std::to_string(audio.channels) + " channels at " +
                    std::to_string(audio.sample_rate) + " Hz");
    if (audio.samples.size() % static_cast<size_t>(audio.channels) != 0)
        throw Error("write_wav " + path.string() + ": " + std::to_string(audio.samples.size()) +
                    " samples is not a multiple of " + std::to_string(audio.channels) + " channels");
    SF_INFO info{};
    info.samplerate = audio.sample_rate;
    info.channels = audio.channels;
    info.format = SF_FORMAT_WAV | SF_FORMAT_PCM_16;
    SndFile file;
    file.f = sf_open(path.c_str(), SFM_WRITE, &info);
    if (!file.f) throw IoError(path, std::string("cannot open for writing: ") + sf_strerror(nullptr));
    // Clip instead of wrapping, and make NaN silent.
    std::vector<float> clipped(audio.samples.size());
    for (size_t i = 0; i < clipped.size(); ++i) {
        const float x = audio.samples[i];
        clipped[i] = std::isnan(x) ? 0.0f : std::clamp(x, -1.0f, 1.0f);
    }
    // Scale float so that +1.0 maps to 32767 rather than wrapping.
    sf_command(file.f, SFC_SET_CLIPPING, nullptr, SF_TRUE);
    const auto frames = static_cast<sf_count_t>(clipped.size() / static_cast<size_t>(audio.channels));
    if (sf_writef_float(file.f, clipped.data(), frames) != frames)
        throw IoError(path, std::string("write failed: ") + sf_strerror(file.f));
    if (sf_close(file.f) != 0) {
        file.f = nullptr;
        throw IoError(path, "close failed");
    }
    file.f = nullptr;
}

void write_wav_s16(const std::filesystem::path& path, const std::vector<std::int16_t>& samples, int rate, int channels) {
    if (rate <= 0 || channels <= 0 || samples.size() % static_cast<size_t>(channels) != 0)
        throw Error("write_wav " + path.string() + ": bad format " + std::to_string(channels) + " channels at " +
                    std::to_string(rate) + " Hz for " + std::to_string(samples.size()) + " samples");
    SF_INFO info{};
    info.samplerate = rate;
    info.channels = channels;
    info.format = SF_FORMAT_WAV | SF_FORMAT_PCM_16;
    SndFile file;
    file.f = sf_open(path.c_str(), SFM_WRITE, &info);
    if (!file.f) throw IoError(path, std::string("cannot open for writing: ") + sf_strerror(nullptr));
    const auto frames = static_cast<sf_count_t>(samples.size() / static_cast<size_t>(channels));
    if (sf_writef_short(file.f, samples.data(), frames) != frames)
        throw IoError(path, std::string("write failed: ") + sf_strerror(file.f));
    if (sf_close(file.f) != 0) {
        file.f = nullptr;
        throw IoError(path, "close failed");
    }
    file.f = nullptr;
}

}  // namespace mofrag::replay
