#pragma once
#include <filesystem>

#include "core/take.h"
#include "replay/c3d.h"

namespace mofrag::replay {

/// Reads a marker take by extension (.c3d, .trc). Beside a take NAME.c3d, NAME.wav and
/// NAME.TextGrid (phones / words tiers) are attached when present.
Take read_take(const std::filesystem::path& path, const C3dReadOptions& options = {});
/// Writes a take by extension (.c3d, .trc).
void write_take(const std::filesystem::path& path, const Take& take);

}  // namespace mofrag::replay
