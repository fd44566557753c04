#pragma once
#include <filesystem>

#include "core/marker_layout.h"

namespace mofrag::replay {

/// Reads LAYOUT.json: {"markers":[{"name":…,"group":…,"vertex":INDEX?},…], "triangles":[[i,j,k],…]?}.
MarkerLayout read_layout_json(const std::filesystem::path& path);
void write_layout_json(const std::filesystem::path& path, const MarkerLayout& layout);

}  // namespace mofrag::replay
