#pragma once
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "core/take.h"

namespace mofrag::replay {

/// Reads any file libsndfile reads (WAV, AIFF, FLAC, …) as float samples.
Audio read_wav(const std::filesystem::path& path);
/// Writes a 16-bit PCM WAV.
void write_wav(const std::filesystem::path& path, const Audio& audio);
/// Writes interleaved 16-bit samples as they are (a capture's own samples, bit for bit).
/// Throws IoError (path and why) when the file cannot be written completely.
void write_wav_s16(const std::filesystem::path& path, const std::vector<std::int16_t>& samples, int rate, int channels);

/// A 16-bit PCM WAV written while it is recorded: every append goes to the file at once and
/// the header's lengths are rewritten after it (libsndfile's automatic header update), so a
/// file cut short by a killed process holds every sample appended. Not thread-safe.
class WavStreamWriter {
public:
    WavStreamWriter() = default;
    ~WavStreamWriter();  ///< closes; errors are swallowed
    WavStreamWriter(const WavStreamWriter&) = delete;
    WavStreamWriter& operator=(const WavStreamWriter&) = delete;
    /// Creates `path` for `channels` interleaved channels at `rate` Hz. Throws IoError.
    void open(const std::filesystem::path& path, int rate, int channels);
    /// Appends `frames` sample frames (frames × channels interleaved samples). Throws IoError.
    void append(const std::int16_t* samples, std::int64_t frames);
    /// Closes the file (its header final). Safe to call twice. Throws IoError.
    void close();
    bool is_open() const { return file_ != nullptr; }
    /// Sample frames appended so far.
    std::int64_t frames() const { return frames_; }

private:
    std::filesystem::path path_;
    void* file_ = nullptr;  // SNDFILE*
    int channels_ = 1;
    std::int64_t frames_ = 0;
};

/// Makes a 16-bit PCM RIFF/WAVE file whose header lengths are wrong (0, or short of the data:
/// a recording cut short by a crash) readable again: the data chunk's and the RIFF chunk's
/// lengths are set from the file's size (whole sample frames; a torn last frame is cut off).
/// Returns the sample frames the file holds. A file whose lengths are right is left as it
/// is. Throws IoError, FormatError (not a PCM WAV with a data chunk).
std::int64_t repair_wav_header(const std::filesystem::path& path);

}  // namespace mofrag::replay
