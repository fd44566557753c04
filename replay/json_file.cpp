#include "replay/json_file.h"

#include <cstdint>
#include <fstream>

#include "core/error.h"
#include "replay/utf8.h"

namespace mofrag::replay {

void require_not_folder(const std::filesystem::path& path) {
    std::error_code ec;
    if (std::filesystem::is_directory(path, ec)) throw IoError(path, "is a folder, expected a file");
}

nlohmann::json read_json_file(const std::filesystem::path& path) {
    require_not_folder(path);
    std::ifstream in(path, std::ios::binary);
    if (!in) throw IoError(path, "cannot open for reading");
    try {
        return nlohmann::json::parse(in);
    } catch (const nlohmann::json::parse_error& e) {
        throw FormatError(path, static_cast<std::int64_t>(e.byte), std::string("not valid JSON: ") + e.what());
    } catch (const nlohmann::json::exception& e) {
        // A number too large for a double is reported as out_of_range, not parse_error.
        throw FormatError(path, std::string("not valid JSON: ") + e.what());
    }
}

std::string json_path(const std::filesystem::path& path) { return utf8_or_latin1(path.native()); }

}  // namespace mofrag::replay
