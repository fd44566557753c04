#include "replay/wav.h"

#include <sndfile.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <fstream>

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

WavStreamWriter::~WavStreamWriter() {
    try {
        close();
    } catch (const Error&) {
        // A destructor reports nothing; close() is where errors are seen.
    }
}

void WavStreamWriter::open(const std::filesystem::path& path, int rate, int channels) {
    close();
    if (rate <= 0 || channels <= 0)
        throw Error("WAV " + path.string() + ": bad format " + std::to_string(channels) + " channels at " +
                    std::to_string(rate) + " Hz");
    SF_INFO info{};
    info.samplerate = rate;
    info.channels = channels;
    info.format = SF_FORMAT_WAV | SF_FORMAT_PCM_16;
    SNDFILE* f = sf_open(path.c_str(), SFM_WRITE, &info);
    if (!f) throw IoError(path, std::string("cannot open for writing: ") + sf_strerror(nullptr));
    // The header follows every write: a killed recording is a whole WAV up to its last append.
    sf_command(f, SFC_SET_UPDATE_HEADER_AUTO, nullptr, SF_TRUE);
    path_ = path;
    file_ = f;
    channels_ = channels;
    frames_ = 0;
}

void WavStreamWriter::append(const std::int16_t* samples, std::int64_t frames) {
    if (!file_ || frames <= 0) return;
    auto* f = static_cast<SNDFILE*>(file_);
    if (sf_writef_short(f, samples, static_cast<sf_count_t>(frames)) != frames)
        throw IoError(path_, std::string("write failed: ") + sf_strerror(f));
    frames_ += frames;
}

void WavStreamWriter::close() {
    if (!file_) return;
    auto* f = static_cast<SNDFILE*>(file_);
    file_ = nullptr;
    if (sf_close(f) != 0) throw IoError(path_, "close failed");
}

namespace {

std::uint32_t le32(const unsigned char* p) {
    return static_cast<std::uint32_t>(p[0]) | static_cast<std::uint32_t>(p[1]) << 8 |
           static_cast<std::uint32_t>(p[2]) << 16 | static_cast<std::uint32_t>(p[3]) << 24;
}

void put_le32(unsigned char* p, std::uint32_t v) {
    for (int i = 0; i < 4; ++i) p[i] = static_cast<unsigned char>(v >> (8 * i));
}

}  // namespace

// libsndfile trusts the lengths in the header, so a file whose header was not rewritten
// after its last samples cannot be repaired through it: the chunks are walked here.
std::int64_t repair_wav_header(const std::filesystem::path& path) {
    std::error_code ec;
    const auto size = std::filesystem::file_size(path, ec);
    if (ec) throw IoError(path, "cannot read: " + ec.message());
    std::fstream io(path, std::ios::in | std::ios::out | std::ios::binary);
    if (!io) throw IoError(path, std::string("cannot open for repair: ") + std::strerror(errno));
    unsigned char head[12];
    if (size < 12 || !io.read(reinterpret_cast<char*>(head), 12) || std::memcmp(head, "RIFF", 4) != 0 ||
        std::memcmp(head + 8, "WAVE", 4) != 0)
        throw FormatError(path, 0, "not a RIFF/WAVE file");
    std::uint64_t at = 12;
    int block_align = 0;
    while (at + 8 <= size) {
        unsigned char chunk[8];
        io.seekg(static_cast<std::streamoff>(at));
        if (!io.read(reinterpret_cast<char*>(chunk), 8)) break;
        const std::uint32_t len = le32(chunk + 4);
        if (std::memcmp(chunk, "fmt ", 4) == 0) {
            unsigned char fmt[16];
            if (len < 16 || !io.read(reinterpret_cast<char*>(fmt), 16))
                throw FormatError(path, static_cast<std::int64_t>(at), "fmt chunk shorter than 16 bytes");
            const int format = fmt[0] | fmt[1] << 8, bits = fmt[14] | fmt[15] << 8;
            block_align = fmt[12] | fmt[13] << 8;
            if (format != 1 || bits != 16 || block_align <= 0)
                throw FormatError(path, static_cast<std::int64_t>(at), "not 16-bit PCM (format " + std::to_string(format) +
                                                                           ", " + std::to_string(bits) + " bits)");
        } else if (std::memcmp(chunk, "data", 4) == 0) {
            if (block_align <= 0) throw FormatError(path, static_cast<std::int64_t>(at), "data chunk before the fmt chunk");
            const std::uint64_t start = at + 8;
            const std::uint64_t frames = (size - start) / static_cast<std::uint64_t>(block_align);
            const std::uint64_t bytes = frames * static_cast<std::uint64_t>(block_align);
            if (start + bytes > 0xffffffffull) throw FormatError(path, static_cast<std::int64_t>(at), "longer than a WAV holds");
            if (len != bytes || le32(head + 4) != start + bytes - 8) {
                unsigned char v[4];
                put_le32(v, static_cast<std::uint32_t>(bytes));
                io.seekp(static_cast<std::streamoff>(at + 4));
                io.write(reinterpret_cast<const char*>(v), 4);
                put_le32(v, static_cast<std::uint32_t>(start + bytes - 8));
                io.seekp(4);
                io.write(reinterpret_cast<const char*>(v), 4);
                io.flush();
                if (!io) throw IoError(path, std::string("cannot rewrite the header: ") + std::strerror(errno));
                io.close();
                if (start + bytes < size) std::filesystem::resize_file(path, start + bytes, ec);
                if (ec) throw IoError(path, "cannot cut the torn last sample frame: " + ec.message());
            }
            return static_cast<std::int64_t>(frames);
        }
        at += 8 + len + (len & 1u);
    }
    throw FormatError(path, "no data chunk");
}

}  // namespace mofrag::replay
