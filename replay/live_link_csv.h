#pragma once
// Live Link Face's CSV take format, as the iOS app records it and Unreal and Blender add-ons
// import it: a header `Timecode,BlendShapeCount,EyeBlinkLeft,…,TongueOut,HeadYaw,…,RightEyeRoll`
// and one row per frame, `HH:MM:SS:FF.fff,61,v0,…,v60` (FF the frame within the second at the
// take's rate, .fff the fraction of that frame).
#include <filesystem>
#include <vector>

#include "core/arkit.h"

namespace mofrag::replay {

/// Writes `frames` at `rate_hz` (their time_s gives the timecode), replacing `path` atomically
/// (replace_file_bytes: an earlier file of that name survives a failed write).
/// Throws IoError.
void write_live_link_csv(const std::filesystem::path& path, const std::vector<FaceWeights>& frames, double rate_hz);

/// Reads a Live Link Face CSV: columns by their header names, in any order (values the file
/// lacks are 0; columns of other names are ignored); times from the timecodes at `rate_hz`,
/// relative to the first row. Throws IoError (unreadable), FormatError (no Timecode column,
/// no shape column, or a row that is not numbers, with its line).
std::vector<FaceWeights> read_live_link_csv(const std::filesystem::path& path, double rate_hz);

}  // namespace mofrag::replay
