#pragma once
#include <string>
#include <string_view>

namespace mofrag::replay {

/// True if `s` is well-formed UTF-8 (no overlong forms, surrogates or code points > U+10FFFF).
bool is_utf8(std::string_view s);

/// Byte offset of the first byte of `s` that does not start a well-formed UTF-8 sequence (as
/// is_utf8 judges it), or std::string_view::npos when there is none.
std::size_t invalid_utf8_at(std::string_view s);

/// `s` unchanged when it is valid UTF-8, else its bytes read as Latin-1 (ISO 8859-1) and
/// re-encoded as UTF-8. `recoded` (optional) is set to whether the Latin-1 path was taken.
/// Labels in old files are 8-bit text in whatever code page the writer used; Latin-1 is the
/// one reading that maps every byte to a character, so nothing is lost.
std::string utf8_or_latin1(std::string_view s, bool* recoded = nullptr);

}  // namespace mofrag::replay
