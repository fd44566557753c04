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

/// A Praat TextGrid: interval tiers over [xmin, xmax] seconds.
struct TextGrid {
    double xmin = 0, xmax = 0;
    std::vector<TextGridTier> tiers;
    /// Problems the reader skipped over (e.g. point tiers, which are not kept); one line each.
    std::vector<std::string> warnings;
    /// Tier with this name (case-insensitive), or nullptr.
    const TextGridTier* tier(const std::string& name) const;
};

/// Reads a TextGrid in the long or the short text form (UTF-8; UTF-16 with BOM accepted;
/// CRLF or LF). Point tiers (TextTier) are skipped with a warning. Throws FormatError.
TextGrid read_textgrid(const std::filesystem::path& path);
/// Parses the bytes of a TextGrid file; `name` is used in error messages only.
TextGrid parse_textgrid(const std::string& text, const std::filesystem::path& name);
/// Writes the long text form (UTF-8).
void write_textgrid(const std::filesystem::path& path, const TextGrid& grid);

/// A grid with "phones" and "words" tiers from a take's segments (gaps as empty intervals).
TextGrid textgrid_from_segments(const std::vector<PhoneSegment>& phones,
                                const std::vector<WordSegment>& words, double xmax);

/// The intervals of a tier whose label is not blank (labels trimmed), in time order, s.
std::vector<Segment> labelled_segments(const TextGridTier& tier);

}  // namespace mofrag::replay
