#pragma once
// Solved weights as JSON: {"format": "mofrag-arkit-weights", "version": 1, "rate_hz": R,
// "shapes": [52 ARKit names, Live Link Face order], "frames": [{"frame": N, "time_s": T,
// "valid": true, "weights": [52], "head_ypr_rad": [yaw, pitch, roll],
// "head_translation_mm": [lateral, up, front]}, …]}.
#include <filesystem>
#include <vector>

#include "core/arkit.h"

namespace mofrag::solve {

/// Writes `frames` at `rate_hz` to `path` (beside it, then renamed into place). Throws IoError.
void write_weights_json(const std::filesystem::path& path, const std::vector<FaceWeights>& frames, double rate_hz);

}  // namespace mofrag::solve
