#pragma once
// Writing whole files so that a failure (a full disk, a file-size limit, a lost mount) says
// why and leaves nothing half-written behind.
#include <filesystem>
#include <string_view>

namespace mofrag::replay {

/// Writes `bytes` to `path` (created or truncated) and syncs it. On any failure the file is
/// removed and IoError says why (strerror: "No space left on device", "File too large", …).
void write_file_bytes(const std::filesystem::path& path, std::string_view bytes);

/// Replaces `path` atomically: writes `bytes` to PATH.tmp (as write_file_bytes), then renames
/// it over `path`. On failure `path` is as it was and no PATH.tmp is left.
void replace_file_bytes(const std::filesystem::path& path, std::string_view bytes);

}  // namespace mofrag::replay
