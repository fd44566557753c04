#include "replay/take_io.h"

#include <algorithm>
#include <cctype>
#include <cstdio>

#include "core/error.h"
#include "replay/textgrid.h"
#include "replay/trc.h"
#include "replay/wav.h"

namespace mofrag::replay {

namespace {
std::string lower_extension(const std::filesystem::path& path) {
    std::string ext = path.extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    return ext;
}

void warn(const C3dReadOptions& options, const std::string& line) {
    if (options.warn)
        options.warn(line);
    else
        std::fprintf(stderr, "mofrag: warning: %s\n", line.c_str());
}

/// NAME.wav and NAME.TextGrid beside the take, when present. A companion file that cannot be
/// read is a warning, not a failure of the take (strict mode: an error).
void attach_companions(const std::filesystem::path& path, Take& take, const C3dReadOptions& options) {
    std::error_code ec;
    auto beside = [&](const char* ext) -> std::optional<std::filesystem::path> {
        std::filesystem::path p = path;
        p.replace_extension(ext);
        if (std::filesystem::is_regular_file(p, ec)) return p;
        return std::nullopt;
    };
    if (auto wav = beside(".wav")) {
        try {
            take.audio = read_wav(*wav);
        } catch (const Error& e) {
            if (options.strict) throw;
            warn(options, std::string(e.what()) + " (audio not attached)");
        }
    }
    std::optional<std::filesystem::path> grid = beside(".TextGrid");
    if (!grid) grid = beside(".textgrid");
    if (grid) {
        try {
            const TextGrid g = read_textgrid(*grid);
            for (const char* name : {"phones", "phone", "phonemes"})
                if (const TextGridTier* t = g.tier(name); t && take.phones.empty()) take.phones = labelled_segments(*t);
            for (const char* name : {"words", "word"})
                if (const TextGridTier* t = g.tier(name); t && take.words.empty()) take.words = labelled_segments(*t);
        } catch (const Error& e) {
            if (options.strict) throw;
            warn(options, std::string(e.what()) + " (segments not attached)");
        }
    }
}
}  // namespace

Take read_take(const std::filesystem::path& path, const C3dReadOptions& options) {
    const std::string ext = lower_extension(path);
    Take take;
    if (ext == ".c3d")
        take = read_c3d(path, options);
    else if (ext == ".trc")
        take = read_trc(path);
    else
        throw FormatError(path, "unknown take format '" + ext + "' (expected .c3d or .trc)");
    attach_companions(path, take, options);
    return take;
}

void write_take(const std::filesystem::path& path, const Take& take) {
    const std::string ext = lower_extension(path);
    if (ext == ".c3d") return write_c3d(path, take);
    if (ext == ".trc") return write_trc(path, take);
    throw UsageError(path.string() + ": unknown take format '" + ext + "' (expected .c3d or .trc)");
}

}  // namespace mofrag::replay
