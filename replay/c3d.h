#pragma once
#include <filesystem>
#include <functional>
#include <string>

#include "core/take.h"

namespace mofrag::replay {

/// How strictly read_c3d treats a badly formatted file.
struct C3dReadOptions {
    /// Lenient (default): read what is readable, one warning per problem.
    /// Strict: throw FormatError on the first problem.
    bool strict = false;
    /// Receives one line per problem in lenient mode; default prints "mofrag: warning: …" to stderr.
    std::function<void(const std::string&)> warn;
    /// Also read ANALOG channels (off saves memory for marker-only work).
    bool read_analog = true;
};

/// Reads a C3D file (Intel, DEC, MIPS; integer or float; any block layout) into a Take.
/// Positions in POINT:UNITS (usually mm) after the POINT scale; samples whose residual word
/// is negative come out Occluded. Throws FormatError / IoError.
Take read_c3d(const std::filesystem::path& path, const C3dReadOptions& options = {});

/// Same as read_c3d, from bytes in memory (`name` is used in messages).
Take read_c3d_bytes(const std::string& bytes, const std::filesystem::path& name,
                    const C3dReadOptions& options = {});

/// Writes an Intel, float C3D that re-reads identically: labels, rate, occlusion (negative
/// residual), residuals, events, timecode, analog. Throws IoError, or Error for a take that
/// cannot be written (e.g. > 2^31 frames).
void write_c3d(const std::filesystem::path& path, const Take& take);

}  // namespace mofrag::replay
