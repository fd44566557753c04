#pragma once
#include <filesystem>

#include "core/take.h"

namespace mofrag::replay {

/// Reads any file libsndfile reads (WAV, AIFF, FLAC, …) as float samples.
Audio read_wav(const std::filesystem::path& path);
/// Writes a 16-bit PCM WAV.
void write_wav(const std::filesystem::path& path, const Audio& audio);

}  // namespace mofrag::replay
