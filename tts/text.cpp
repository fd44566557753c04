#include "tts/text.h"

#include <algorithm>
#include <cstdint>
#include <cctype>
#include <cstdio>
#include <cstring>

#include "core/error.h"

namespace mofrag::tts {

namespace {

struct Fold {
    char32_t cp;
    const char* ascii;
};

// Letters U+00C0–U+017F with their ASCII spelling: the base letter of the canonical
// decomposition, or the usual transliteration for letters without one (Æ, Ø, ß, Þ, Ł, Œ, …).
// Sorted by code point.
constexpr Fold kLetters[] = {
    {0x00C0, "A"}, {0x00C1, "A"}, {0x00C2, "A"}, {0x00C3, "A"}, {0x00C4, "A"}, {0x00C5, "A"}, {0x00C6, "AE"}, {0x00C7, "C"},
    {0x00C8, "E"}, {0x00C9, "E"}, {0x00CA, "E"}, {0x00CB, "E"}, {0x00CC, "I"}, {0x00CD, "I"}, {0x00CE, "I"}, {0x00CF, "I"},
    {0x00D0, "D"}, {0x00D1, "N"}, {0x00D2, "O"}, {0x00D3, "O"}, {0x00D4, "O"}, {0x00D5, "O"}, {0x00D6, "O"}, {0x00D8, "O"},
    {0x00D9, "U"}, {0x00DA, "U"}, {0x00DB, "U"}, {0x00DC, "U"}, {0x00DD, "Y"}, {0x00DE, "Th"}, {0x00DF, "ss"}, {0x00E0, "a"},
    {0x00E1, "a"}, {0x00E2, "a"}, {0x00E3, "a"}, {0x00E4, "a"}, {0x00E5, "a"}, {0x00E6, "ae"}, {0x00E7, "c"}, {0x00E8, "e"},
    {0x00E9, "e"}, {0x00EA, "e"}, {0x00EB, "e"}, {0x00EC, "i"}, {0x00ED, "i"}, {0x00EE, "i"}, {0x00EF, "i"}, {0x00F0, "d"},
    {0x00F1, "n"}, {0x00F2, "o"}, {0x00F3, "o"}, {0x00F4, "o"}, {0x00F5, "o"}, {0x00F6, "o"}, {0x00F8, "o"}, {0x00F9, "u"},
    {0x00FA, "u"}, {0x00FB, "u"}, {0x00FC, "u"}, {0x00FD, "y"}, {0x00FE, "th"}, {0x00FF, "y"}, {0x0100, "A"}, {0x0101, "a"},
    {0x0102, "A"}, {0x0103, "a"}, {0x0104, "A"}, {0x0105, "a"}, {0x0106, "C"}, {0x0107, "c"}, {0x0108, "C"}, {0x0109, "c"},
    {0x010A, "C"}, {0x010B, "c"}, {0x010C, "C"}, {0x010D, "c"}, {0x010E, "D"}, {0x010F, "d"}, {0x0110, "D"}, {0x0111, "d"},
    {0x0112, "E"}, {0x0113, "e"}, {0x0114, "E"}, {0x0115, "e"}, {0x0116, "E"}, {0x0117, "e"}, {0x0118, "E"}, {0x0119, "e"},
    {0x011A, "E"}, {0x011B, "e"}, {0x011C, "G"}, {0x011D, "g"}, {0x011E, "G"}, {0x011F, "g"}, {0x0120, "G"}, {0x0121, "g"},
    {0x0122, "G"}, {0x0123, "g"}, {0x0124, "H"}, {0x0125, "h"}, {0x0126, "H"}, {0x0127, "h"}, {0x0128, "I"}, {0x0129, "i"},
    {0x012A, "I"}, {0x012B, "i"}, {0x012C, "I"}, {0x012D, "i"}, {0x012E, "I"}, {0x012F, "i"}, {0x0130, "I"}, {0x0131, "i"},
    {0x0132, "IJ"}, {0x0133, "ij"}, {0x0134, "J"}, {0x0135, "j"}, {0x0136, "K"}, {0x0137, "k"}, {0x0139, "L"}, {0x013A, "l"},
    {0x013B, "L"}, {0x013C, "l"}, {0x013D, "L"}, {0x013E, "l"}, {0x013F, "L"}, {0x0140, "l"}, {0x0141, "L"}, {0x0142, "l"},
    {0x0143, "N"}, {0x0144, "n"}, {0x0145, "N"}, {0x0146, "n"}, {0x0147, "N"}, {0x0148, "n"}, {0x0149, "n"}, {0x014C, "O"},
    {0x014D, "o"}, {0x014E, "O"}, {0x014F, "o"}, {0x0150, "O"}, {0x0151, "o"}, {0x0152, "OE"}, {0x0153, "oe"}, {0x0154, "R"},
    {0x0155, "r"}, {0x0156, "R"}, {0x0157, "r"}, {0x0158, "R"}, {0x0159, "r"}, {0x015A, "S"}, {0x015B, "s"}, {0x015C, "S"},
    {0x015D, "s"}, {0x015E, "S"}, {0x015F, "s"}, {0x0160, "S"}, {0x0161, "s"}, {0x0162, "T"}, {0x0163, "t"}, {0x0164, "T"},
    {0x0165, "t"}, {0x0166, "T"}, {0x0167, "t"}, {0x0168, "U"}, {0x0169, "u"}, {0x016A, "U"}, {0x016B, "u"}, {0x016C, "U"},
    {0x016D, "u"}, {0x016E, "U"}, {0x016F, "u"}, {0x0170, "U"}, {0x0171, "u"}, {0x0172, "U"}, {0x0173, "u"}, {0x0174, "W"},
    {0x0175, "w"}, {0x0176, "Y"}, {0x0177, "y"}, {0x0178, "Y"}, {0x0179, "Z"}, {0x017A, "z"}, {0x017B, "Z"}, {0x017C, "z"},
    {0x017D, "Z"}, {0x017E, "z"}, {0x017F, "s"},
};

// Punctuation and spaces with an ASCII equivalent (folded without a warning).
constexpr Fold kPunctuation[] = {
    {0x00A0, " "},   {0x00AB, "\""}, {0x00AD, ""},    {0x00BB, "\""},  {0x2002, " "},  {0x2003, " "},
    {0x2009, " "},   {0x200B, ""},   {0x2010, "-"},   {0x2011, "-"},   {0x2012, "-"},  {0x2013, "-"},
    {0x2014, " - "}, {0x2018, "'"},  {0x2019, "'"},   {0x201A, "'"},   {0x201C, "\""}, {0x201D, "\""},
    {0x201E, "\""},  {0x2026, "..."}, {0x202F, " "},  {0x2032, "'"},   {0x2033, "\""},
};

const char* lookup(const Fold* begin, const Fold* end, char32_t cp) {
    const Fold* it = std::lower_bound(begin, end, cp, [](const Fold& f, char32_t c) { return f.cp < c; });
    return it != end && it->cp == cp ? it->ascii : nullptr;
}

// Decodes one UTF-8 sequence at text[i]; returns its length (0: malformed) and the code point.
std::size_t decode(const std::string& text, std::size_t i, char32_t* cp) {
    const auto b = [&](std::size_t k) { return static_cast<unsigned char>(text[k]); };
    const unsigned char c = b(i);
    std::size_t n;
    char32_t v, min;
    if (c < 0x80) {
        *cp = c;
        return 1;
    } else if ((c & 0xE0) == 0xC0) {
        n = 2, v = c & 0x1F, min = 0x80;
    } else if ((c & 0xF0) == 0xE0) {
        n = 3, v = c & 0x0F, min = 0x800;
    } else if ((c & 0xF8) == 0xF0) {
        n = 4, v = c & 0x07, min = 0x10000;
    } else {
        return 0;
    }
    if (i + n > text.size()) return 0;
    for (std::size_t k = 1; k < n; ++k) {
        if ((b(i + k) & 0xC0) != 0x80) return 0;
        v = (v << 6) | (b(i + k) & 0x3F);
    }
    if (v < min || v > 0x10FFFF || (v >= 0xD800 && v <= 0xDFFF)) return 0;
    *cp = v;
    return n;
}

constexpr int kMaxPieceWords = kMaxSpeechPieceWords;

bool has_alnum(const std::string& s) {
    return std::any_of(s.begin(), s.end(), [](char c) { return std::isalnum(static_cast<unsigned char>(c)) != 0; });
}

// Cuts a sentence of more than kMaxPieceWords words into pieces of at most that many: after
// the last comma, semicolon or colon of the piece when it has one, else before the word
// that would make it too long.
std::vector<std::string> split_long(const std::string& s) {
    std::vector<std::string> out;
    constexpr size_t npos = std::string::npos;
    size_t start = 0, last_break = npos;
    int words = 0, words_at_break = 0;
    bool in_word = false;
    for (size_t i = 0; i < s.size(); ++i) {
        const bool space = std::isspace(static_cast<unsigned char>(s[i])) != 0;
        if (!space && !in_word) {
            if (words == kMaxPieceWords) {
                const size_t cut = last_break != npos ? last_break : i;
                out.push_back(s.substr(start, cut - start));
                start = cut;
                words = last_break != npos ? words - words_at_break : 0;
                last_break = npos;
            }
            ++words;
        }
        in_word = !space;
        if (!space && std::strchr(",;:", s[i]) && (i + 1 >= s.size() || std::isspace(static_cast<unsigned char>(s[i + 1])))) {
            last_break = i + 1;
            words_at_break = words;
        }
    }
    out.push_back(s.substr(start));
    return out;
}

bool is_space(char32_t c) { return c == ' ' || c == '\t' || c == '\n' || c == '\r' || c == '\f' || c == '\v'; }

}  // namespace

std::optional<std::size_t> invalid_utf8_offset(const std::string& text) {
    for (std::size_t i = 0; i < text.size();) {
        char32_t cp;
        const std::size_t n = decode(text, i, &cp);
        if (n == 0) return i;
        i += n;
    }
    return std::nullopt;
}

SpeakableText speakable_text(const std::string& text) {
    if (const auto bad = invalid_utf8_offset(text)) {
        char hex[8];
        std::snprintf(hex, sizeof hex, "0x%02X", static_cast<unsigned>(static_cast<unsigned char>(text[*bad])));
        throw UsageError("text is not valid UTF-8: byte " + std::to_string(*bad) + " (" + hex +
                         ") does not start a well-formed sequence");
    }
    SpeakableText out;
    out.ascii.reserve(text.size());
    // Word by word (runs between white space), so a warning can name the word.
    constexpr int kMaxWarnings = 20;
    int changed = 0;
    std::size_t i = 0;
    while (i < text.size()) {
        char32_t cp;
        std::size_t n = decode(text, i, &cp);
        if (is_space(cp)) {
            out.ascii += static_cast<char>(cp);
            i += n;
            continue;
        }
        const std::size_t word_begin = i;
        std::string word_ascii, dropped;
        bool folded = false;
        while (i < text.size()) {
            n = decode(text, i, &cp);
            if (is_space(cp)) break;
            if (cp < 0x80) {
                word_ascii += static_cast<char>(cp);
            } else if (const char* a = lookup(std::begin(kLetters), std::end(kLetters), cp)) {
                word_ascii += a;
                folded = true;
            } else if (const char* p = lookup(std::begin(kPunctuation), std::end(kPunctuation), cp)) {
                word_ascii += p;
            } else {
                dropped += (dropped.empty() ? "" : " ") + text.substr(i, n);
            }
            i += n;
        }
        const std::string word = text.substr(word_begin, i - word_begin);
        if ((folded || !dropped.empty()) && ++changed > kMaxWarnings) {
            // counted for the summary line below
        } else if (!dropped.empty()) {
            out.warnings.push_back("\"" + word + "\": " + dropped + " cannot be spoken and " +
                                   (word_ascii.empty() ? "the word is left out"
                                                       : "is left out (spoken as \"" + word_ascii + "\")"));
        } else if (folded) {
            out.warnings.push_back("\"" + word + "\" is spoken as \"" + word_ascii + "\"");
        }
        out.ascii += word_ascii;
    }
    if (changed > kMaxWarnings)
        out.warnings.push_back("… and " + std::to_string(changed - kMaxWarnings) + " more word(s) with non-ASCII letters");
    return out;
}

std::vector<std::string> speech_pieces(const std::string& text) {
    std::vector<std::string> sentences;
    std::string cur;
    for (size_t i = 0; i < text.size(); ++i) {
        cur += text[i];
        if (text[i] != '.' && text[i] != '!' && text[i] != '?') continue;
        size_t j = i + 1;
        if (j >= text.size() || !std::isspace(static_cast<unsigned char>(text[j]))) continue;
        while (j < text.size() && std::isspace(static_cast<unsigned char>(text[j]))) ++j;
        const unsigned char next = j < text.size() ? static_cast<unsigned char>(text[j]) : 'A';
        if (std::isupper(next) || std::isdigit(next) || next == '"' || next == '\'') {
            sentences.push_back(cur);
            cur.clear();
        }
    }
    if (!cur.empty()) sentences.push_back(cur);
    std::vector<std::string> pieces;
    for (const auto& s : sentences)
        for (const auto& p : split_long(s)) {
            if (!pieces.empty() && (!has_alnum(p) || !has_alnum(pieces.back()))) pieces.back() += p;
            else pieces.push_back(p);
        }
    return pieces;
}

}  // namespace mofrag::tts
