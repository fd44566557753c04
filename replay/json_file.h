#pragma once
#include <filesystem>
#include <nlohmann/json.hpp>

namespace mofrag::replay {

/// Parses a JSON file. Throws IoError if it cannot be opened, FormatError (with the byte
/// offset) if it is not valid JSON.
nlohmann::json read_json_file(const std::filesystem::path& path);

}  // namespace mofrag::replay
