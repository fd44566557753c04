#pragma once
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

#include "core/take.h"
#include "replay/c3d.h"

namespace mofrag::replay {

/// How `inspect_file` reads the file.
struct InspectOptions {
    bool strict = false;  ///< reject a badly formatted C3D instead of reading what is readable
    C3dReadOptions::ZeroSamples zeros = C3dReadOptions::ZeroSamples::Occluded;  ///< C3D samples at (0, 0, 0)
    bool valid(std::string* why) const;  ///< false + reason for a bad combination
};

/// Gaps of one marker: maximal runs of frames without a usable position (at the start and
/// end of the take too). Ranges are inclusive file frame numbers (MarkerFrame::index).
struct MarkerGaps {
    std::string name;
    std::vector<std::pair<std::int64_t, std::int64_t>> ranges;
    std::int64_t longest = 0;  ///< frames in the longest gap; 0 without gaps
};

/// Gaps of every marker of `take`, in layout order.
std::vector<MarkerGaps> marker_gaps(const Take& take);

/// Summary of a C3D, TRC, TextGrid or OBJ file (chosen by extension) as one JSON object, the
/// one `mofrag inspect --json` prints. Every string in it is valid UTF-8. Throws IoError,
/// FormatError (also for an unknown extension).
nlohmann::json inspect_file(const std::filesystem::path& path, const InspectOptions& options = {});

/// The report of inspect_file as lines for a person (ends with a newline).
std::string inspect_text(const nlohmann::json& report);

/// The report as indented JSON text; bytes that are not UTF-8 (none are expected) are
/// replaced rather than thrown on.
/// indent -1: one line.
std::string inspect_json_text(const nlohmann::json& report, int indent = 2);

}  // namespace mofrag::replay
