#include "replay/take_io.h"

#include <algorithm>
#include <cctype>

#include "core/error.h"

namespace mofrag::replay {

namespace {
std::string lower_extension(const std::filesystem::path& path) {
    std::string ext = path.extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    return ext;
}
}  // namespace

Take read_take(const std::filesystem::path& path, const C3dReadOptions& options) {
    const std::string ext = lower_extension(path);
    if (ext == ".c3d") return read_c3d(path, options);
    throw FormatError(path, "unknown take format '" + ext + "' (expected .c3d or .trc)");
}

void write_take(const std::filesystem::path& path, const Take& take) {
    const std::string ext = lower_extension(path);
    if (ext == ".c3d") return write_c3d(path, take);
    throw UsageError(path.string() + ": unknown take format '" + ext + "' (expected .c3d or .trc)");
}

}  // namespace mofrag::replay
