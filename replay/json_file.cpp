#include "replay/json_file.h"

#include <cstdint>
#include <fstream>

#include "core/error.h"

namespace mofrag::replay {

nlohmann::json read_json_file(const std::filesystem::path& path) {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw IoError(path, "cannot open for reading");
    try {
        return nlohmann::json::parse(in);
    } catch (const nlohmann::json::parse_error& e) {
        throw FormatError(path, static_cast<std::int64_t>(e.byte), std::string("not valid JSON: ") + e.what());
    }
}

}  // namespace mofrag::replay
