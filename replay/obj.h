#pragma once
#include <filesystem>

#include "core/mesh.h"

namespace mofrag::replay {

struct ObjReadOptions {
    bool triangulate = true;  ///< split quads / polygons into triangles (fan), else reject them
};

/// Reads an OBJ (tinyobjloader); vertex order kept exactly as in the file.
Mesh read_obj(const std::filesystem::path& path, const ObjReadOptions& options = {});
/// Writes V, F (and N, UV when present) as OBJ.
void write_obj(const std::filesystem::path& path, const Mesh& mesh);

}  // namespace mofrag::replay
