#pragma once
// Line-oriented text files that people write by hand (prompts, candidate sentences, lexicons):
// UTF-8, one entry a line, read with the file and line named in every error.
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace mofrag::replay {

/// One line of a text file.
struct TextLine {
    int number = 0;           ///< line number, from 1
    std::int64_t offset = 0;  ///< byte offset of the line's first byte in the file
    std::string text;         ///< the line without its line end (LF or CRLF)
};

/// Reads the UTF-8 text file `path` as lines (a UTF-8 byte-order mark at the start is
/// skipped; LF or CRLF). `what` names the file in errors ("prompts", "lexicon"). Throws IoError
/// for a folder or a file that cannot be read, FormatError "PATH: byte B: line N: byte 0xE9
/// is not UTF-8 …" for a line that is not well-formed UTF-8, and, when `max_line_chars` > 0,
/// FormatError for a line of more than that many characters (code points).
std::vector<TextLine> read_text_lines(const std::filesystem::path& path, const std::string& what,
                                      std::size_t max_line_chars = 0);

/// Characters (UTF-8 code points) of `s`: its bytes that do not continue a sequence.
std::size_t utf8_length(const std::string& s);

}  // namespace mofrag::replay
