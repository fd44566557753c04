#pragma once
#include <filesystem>

#include "core/take.h"

namespace mofrag::replay {

/// Reads a TRC (OpenSim / Motion Analysis) marker file; empty cells are occluded samples.
Take read_trc(const std::filesystem::path& path);
/// Writes a TRC file; occluded samples are written as empty cells.
void write_trc(const std::filesystem::path& path, const Take& take);

}  // namespace mofrag::replay
