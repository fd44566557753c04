#pragma once
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

namespace mofrag::replay {

/// Parses a JSON file. Throws IoError if it cannot be opened (or is a folder), FormatError
/// (with the byte offset) if it is not valid JSON.
nlohmann::json read_json_file(const std::filesystem::path& path);

/// `path` as a string nlohmann::json can always dump: its bytes when they are UTF-8, else
/// read as Latin-1 (a file name holds whatever bytes the file system was given).
std::string json_path(const std::filesystem::path& path);

/// Throws IoError "is a folder, expected a file" when `path` names a directory (opening one
/// for reading succeeds on Linux and then reads as an empty or unreadable file).
void require_not_folder(const std::filesystem::path& path);

}  // namespace mofrag::replay
