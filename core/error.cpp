#include "core/error.h"

#include <cstdio>
#include <cstdlib>

namespace mofrag {

namespace {
std::string format_message(const std::filesystem::path& path, std::int64_t offset,
                           const std::string& detail) {
    std::string m = path.string();
    if (offset >= 0) m += ": byte " + std::to_string(offset);
    return m + ": " + detail;
}
}  // namespace

FormatError::FormatError(const std::filesystem::path& path, std::int64_t offset,
                         const std::string& detail)
    : Error(format_message(path, offset, detail)), path_(path), offset_(offset) {}

FormatError::FormatError(const std::filesystem::path& path, const std::string& detail)
    : Error(format_message(path, -1, detail)), path_(path) {}

IoError::IoError(const std::filesystem::path& path, const std::string& detail)
    : Error(path.string() + ": " + detail) {}

void assertion_failed(const char* expr, const char* file, int line, const char* msg) {
    std::fprintf(stderr, "mofrag: internal error: %s:%d: assertion `%s` failed%s%s\n", file, line,
                 expr, msg ? ": " : "", msg ? msg : "");
    std::abort();
}

}  // namespace mofrag
