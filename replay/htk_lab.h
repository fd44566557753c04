#pragma once
#include <filesystem>
#include <vector>

#include "core/take.h"

namespace mofrag::replay {

/// Reads an HTK label file (`start end label`, 100 ns units) or a Festival/xwaves .lab
/// (`end_time colour label` after a `#` line). Format detected from the content.
std::vector<Segment> read_lab(const std::filesystem::path& path);
/// Writes HTK format (100 ns units).
void write_htk_lab(const std::filesystem::path& path, const std::vector<Segment>& segments);

}  // namespace mofrag::replay
