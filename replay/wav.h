#pragma once
#include <cstdint>
#include <filesystem>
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

}  // namespace mofrag::replay
