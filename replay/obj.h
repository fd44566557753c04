#pragma once
#include <filesystem>
#include <functional>
#include <string>

#include "core/mesh.h"

namespace mofrag::replay {

struct ObjReadOptions {
    bool triangulate = true;  ///< split quads / polygons into triangles (fan), else reject them
    /// Lines that break the format (a `v` with fewer than 3 coordinates or one that is not a
    /// finite number, an `f` with fewer than 3 corners). Lenient (default): one warning per
    /// line, the line read as tinyobjloader reads it (missing / unreadable coordinates 0,
    /// short faces dropped). Strict: FormatError naming the line.
    bool strict = false;
    /// Receives one line per problem in lenient mode; default prints "mofrag: warning: …" to stderr.
    std::function<void(const std::string&)> warn;
};

/// Reads an OBJ (tinyobjloader); vertex order kept exactly as in the file. Throws IoError
/// (also for a folder), FormatError.
Mesh read_obj(const std::filesystem::path& path, const ObjReadOptions& options = {});
/// Writes V, F (and N, UV when present) as OBJ.
void write_obj(const std::filesystem::path& path, const Mesh& mesh);

}  // namespace mofrag::replay
