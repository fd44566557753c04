#pragma once
#include <filesystem>

#include "core/marker_layout.h"
#include "core/mesh.h"

namespace mofrag::replay {

/// Reads LAYOUT.json: {"markers":[{"name":…,"group":…,"vertex":INDEX?},…], "triangles":[[i,j,k],…]?}.
MarkerLayout read_layout_json(const std::filesystem::path& path);
/// Throws FormatError (with `path`, the layout file, and the marker's name) when a marker's
/// `vertex` is not a vertex of `mesh` (0 ≤ vertex < #vertices). Markers without one pass.
void validate_layout(const MarkerLayout& layout, const Mesh& mesh, const std::filesystem::path& path);
void write_layout_json(const std::filesystem::path& path, const MarkerLayout& layout);

}  // namespace mofrag::replay
