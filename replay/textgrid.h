#pragma once
#include <filesystem>
#include <string>
#include <vector>

#include "core/take.h"

namespace mofrag::replay {

/// One interval tier of a Praat TextGrid.
struct TextGridTier {
    std::string name;
    std::vector<Segment> intervals;  ///< includes empty-label intervals as stored
};

struct TextGrid {
    double xmin = 0, xmax = 0;
    std::vector<TextGridTier> tiers;
    /// Tier with this name (case-insensitive), or nullptr.
    const TextGridTier* tier(const std::string& name) const;
};

/// Reads a TextGrid in the long or the short text form (UTF-8; UTF-16 with BOM accepted).
TextGrid read_textgrid(const std::filesystem::path& path);
TextGrid parse_textgrid(const std::string& text, const std::filesystem::path& name);
/// Writes the long text form.
void write_textgrid(const std::filesystem::path& path, const TextGrid& grid);

/// A grid with "phones" and "words" tiers from a take's segments (gaps as empty intervals).
TextGrid textgrid_from_segments(const std::vector<PhoneSegment>& phones,
                                const std::vector<WordSegment>& words, double xmax);

}  // namespace mofrag::replay
