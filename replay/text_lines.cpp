#include "replay/text_lines.h"

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>

#include "core/error.h"
#include "replay/json_file.h"
#include "replay/utf8.h"

namespace mofrag::replay {

std::size_t utf8_length(const std::string& s) {
    std::size_t n = 0;
    for (char c : s) n += (static_cast<unsigned char>(c) & 0xC0) != 0x80;
    return n;
}

std::vector<TextLine> read_text_lines(const std::filesystem::path& path, const std::string& what,
                                      std::size_t max_line_chars) {
    require_not_folder(path);
    std::ifstream in(path, std::ios::binary);
    if (!in) throw IoError(path, "cannot open the " + what + " file: " + std::strerror(errno));
    std::ostringstream ss;
    ss << in.rdbuf();
    if (in.bad()) throw IoError(path, "read error");
    const std::string bytes = ss.str();
    std::vector<TextLine> out;
    std::size_t pos = bytes.compare(0, 3, "\xEF\xBB\xBF") == 0 ? 3 : 0;  // a BOM is not text
    for (int number = 1; pos < bytes.size(); ++number) {
        std::size_t end = bytes.find('\n', pos);
        if (end == std::string::npos) end = bytes.size();
        TextLine line{number, static_cast<std::int64_t>(pos), bytes.substr(pos, end - pos)};
        if (!line.text.empty() && line.text.back() == '\r') line.text.pop_back();
        if (const std::size_t bad = invalid_utf8_at(line.text); bad != std::string::npos) {
            char hex[8];
            std::snprintf(hex, sizeof hex, "0x%02X", static_cast<unsigned>(static_cast<unsigned char>(line.text[bad])));
            throw FormatError(path, line.offset + static_cast<std::int64_t>(bad),
                              "line " + std::to_string(number) + ": byte " + hex + " (column " +
                                  std::to_string(bad + 1) + ") is not UTF-8; save the " + what + " file as UTF-8");
        }
        if (max_line_chars > 0 && utf8_length(line.text) > max_line_chars)
            throw FormatError(path, line.offset,
                              "line " + std::to_string(number) + ": " + std::to_string(utf8_length(line.text)) +
                                  " characters, more than the " + std::to_string(max_line_chars) +
                                  " a line of a " + what + " file may have");
        out.push_back(std::move(line));
        pos = end + 1;
    }
    return out;
}

}  // namespace mofrag::replay
