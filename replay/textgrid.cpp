#include "replay/textgrid.h"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <fstream>
#include <sstream>

#include "core/error.h"
#include "replay/json_file.h"

namespace mofrag::replay {

namespace {

void append_utf8(std::string& out, std::uint32_t cp) {
    if (cp < 0x80) {
        out += static_cast<char>(cp);
    } else if (cp < 0x800) {
        out += static_cast<char>(0xC0 | (cp >> 6));
        out += static_cast<char>(0x80 | (cp & 0x3F));
    } else if (cp < 0x10000) {
        out += static_cast<char>(0xE0 | (cp >> 12));
        out += static_cast<char>(0x80 | ((cp >> 6) & 0x3F));
        out += static_cast<char>(0x80 | (cp & 0x3F));
    } else {
        out += static_cast<char>(0xF0 | (cp >> 18));
        out += static_cast<char>(0x80 | ((cp >> 12) & 0x3F));
        out += static_cast<char>(0x80 | ((cp >> 6) & 0x3F));
        out += static_cast<char>(0x80 | (cp & 0x3F));
    }
}

// Praat writes UTF-16 (with a byte-order mark) when a label needs it; everything else is
// UTF-8 or ASCII. Returns UTF-8 without a BOM.
std::string as_utf8(const std::string& bytes, const std::filesystem::path& name) {
    auto u = [&](size_t i) { return static_cast<unsigned char>(bytes[i]); };
    if (bytes.size() >= 3 && u(0) == 0xEF && u(1) == 0xBB && u(2) == 0xBF) return bytes.substr(3);
    const bool le = bytes.size() >= 2 && u(0) == 0xFF && u(1) == 0xFE;
    const bool be = bytes.size() >= 2 && u(0) == 0xFE && u(1) == 0xFF;
    if (!le && !be) return bytes;
    if (bytes.size() % 2 != 0) throw FormatError(name, static_cast<std::int64_t>(bytes.size() - 1), "UTF-16 text with an odd number of bytes");
    std::string out;
    out.reserve(bytes.size() / 2);
    auto unit = [&](size_t i) -> std::uint32_t { return le ? (u(i) | (u(i + 1) << 8)) : ((u(i) << 8) | u(i + 1)); };
    for (size_t i = 2; i + 1 < bytes.size(); i += 2) {
        std::uint32_t c = unit(i);
        if (c >= 0xD800 && c < 0xDC00 && i + 3 < bytes.size()) {
            const std::uint32_t d = unit(i + 2);
            if (d >= 0xDC00 && d < 0xE000) {
                c = 0x10000 + ((c - 0xD800) << 10) + (d - 0xDC00);
                i += 2;
            } else {
                c = 0xFFFD;
            }
        } else if (c >= 0xD800 && c < 0xE000) {
            c = 0xFFFD;  // unpaired surrogate
        }
        append_utf8(out, c);
    }
    return out;
}

struct Token {
    enum Kind { Number, String, Flag } kind;
    double number = 0;
    std::string text;  // string contents or flag name
    size_t offset = 0;
};

bool is_space(char c) { return c == ' ' || c == '\t' || c == '\n' || c == '\r' || c == '\f' || c == '\v'; }

// Praat's text format is a sequence of values; everything else (`xmin =`, `item [1]:`,
// `intervals: size =`) is decoration. Both the long and the short form therefore reduce to
// the same token stream: numbers, "strings" (with "" for a quote) and <flags>.
std::vector<Token> tokenize(const std::string& s, const std::filesystem::path& name) {
    std::vector<Token> out;
    size_t i = 0;
    const size_t n = s.size();
    while (i < n) {
        const char c = s[i];
        if (is_space(c)) {
            ++i;
        } else if (c == '"') {
            Token t{Token::String, 0, {}, i};
            ++i;
            for (;;) {
                if (i >= n) throw FormatError(name, static_cast<std::int64_t>(t.offset), "unterminated string");
                if (s[i] == '"') {
                    if (i + 1 < n && s[i + 1] == '"') {
                        t.text += '"';
                        i += 2;
                        continue;
                    }
                    ++i;
                    break;
                }
                t.text += s[i++];
            }
            out.push_back(std::move(t));
        } else if (c == '!') {  // comment to the end of the line
            while (i < n && s[i] != '\n') ++i;
        } else if (c == '[') {  // `item [1]:` — an index, not a value
            while (i < n && s[i] != ']' && s[i] != '\n') ++i;
            if (i < n && s[i] == ']') ++i;
        } else if (c == '<') {
            const size_t start = i;
            while (i < n && s[i] != '>' && s[i] != '\n') ++i;
            out.push_back({Token::Flag, 0, s.substr(start + 1, i - start - 1), start});
            if (i < n && s[i] == '>') ++i;
        } else {
            const size_t start = i;
            while (i < n && !is_space(s[i]) && s[i] != '"' && s[i] != '[' && s[i] != '<' && s[i] != '!') ++i;
            double v = 0;
            const char* b = s.data() + start;
            const char* e = s.data() + i;
            if (*b == '+') ++b;
            auto r = std::from_chars(b, e, v);
            if (r.ec == std::errc() && r.ptr == e) out.push_back({Token::Number, v, {}, start});
            // anything else is a label such as `xmin` or `=`
        }
    }
    return out;
}

class Reader {
public:
    Reader(std::vector<Token> tokens, const std::filesystem::path& name, size_t size)
        : t_(std::move(tokens)), name_(name), size_(size) {}

    size_t remaining() const { return t_.size() - pos_; }
    bool at_end() const { return pos_ >= t_.size(); }
    const Token* peek() const { return at_end() ? nullptr : &t_[pos_]; }

    [[noreturn]] void fail(const std::string& what) const {
        const auto off = at_end() ? size_ : t_[pos_].offset;
        throw FormatError(name_, static_cast<std::int64_t>(off), what);
    }

    double number(const char* what) {
        if (at_end()) fail(std::string("file ends where ") + what + " (a number) was expected");
        if (t_[pos_].kind != Token::Number) fail(std::string("expected ") + what + " (a number)");
        const double v = t_[pos_].number;
        if (!std::isfinite(v)) fail(std::string(what) + " is not finite");
        ++pos_;
        return v;
    }

    std::int64_t count(const char* what, size_t tokens_each) {
        const double v = number(what);
        --pos_;
        if (v < 0 || v != std::floor(v)) fail(std::string(what) + " must be a non-negative integer");
        // Every element needs tokens_each further tokens; a count beyond that is a lie.
        if (v > static_cast<double>(remaining() - 1) / static_cast<double>(tokens_each))
            fail(std::string(what) + " is " + std::to_string(static_cast<long long>(v)) + " but the file holds at most " +
                 std::to_string((remaining() - 1) / tokens_each));
        ++pos_;
        return static_cast<std::int64_t>(v);
    }

    std::string flag() {
        if (at_end() || t_[pos_].kind != Token::Flag) fail("expected <exists> or <absent>");
        return t_[pos_++].text;
    }

    std::string string(const char* what) {
        if (at_end()) fail(std::string("file ends where ") + what + " (a string) was expected");
        if (t_[pos_].kind != Token::String) fail(std::string("expected ") + what + " (a quoted string)");
        return t_[pos_++].text;
    }

private:
    std::vector<Token> t_;
    std::filesystem::path name_;
    size_t size_;
    size_t pos_ = 0;
};

void put_number(std::string& s, double x) {
    char buf[32];
    auto r = std::to_chars(buf, buf + sizeof buf, x);
    s.append(buf, r.ptr);
}

void put_string(std::string& s, const std::string& text) {
    s += '"';
    for (char c : text) {
        if (c == '"') s += '"';
        s += c;
    }
    s += '"';
}

std::string lower(std::string s) {
    for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    return s;
}

std::string trim(const std::string& s) {
    size_t b = 0, e = s.size();
    while (b < e && is_space(s[b])) ++b;
    while (e > b && is_space(s[e - 1])) --e;
    return s.substr(b, e - b);
}

TextGridTier tier_from_segments(const std::string& name, std::vector<Segment> segs, double xmax) {
    std::stable_sort(segs.begin(), segs.end(), [](const Segment& a, const Segment& b) { return a.start_s < b.start_s; });
    TextGridTier tier{name, {}};
    double t = 0;
    for (const auto& s : segs) {
        const double start = std::max(s.start_s, t);  // overlaps are cut, never reordered
        const double end = std::min(s.end_s, xmax);
        if (!(end > start)) continue;
        if (start > t) tier.intervals.push_back({"", t, start});
        tier.intervals.push_back({s.label, start, end});
        t = end;
    }
    if (xmax > t || tier.intervals.empty()) tier.intervals.push_back({"", t, std::max(xmax, t)});
    return tier;
}

}  // namespace

const TextGridTier* TextGrid::tier(const std::string& name) const {
    const std::string want = lower(name);
    for (const auto& t : tiers)
        if (lower(t.name) == want) return &t;
    return nullptr;
}

TextGrid parse_textgrid(const std::string& bytes, const std::filesystem::path& name) {
    if (bytes.empty()) throw FormatError(name, 0, "empty file");
    const std::string text = as_utf8(bytes, name);
    Reader r(tokenize(text, name), name, text.size());

    const std::string file_type = r.string("File type");
    if (file_type.rfind("ooBinaryFile", 0) == 0) r.fail("binary TextGrids are not supported; save as text from Praat");
    if (file_type.rfind("ooTextFile", 0) != 0) r.fail("File type is \"" + file_type + "\", expected \"ooTextFile\"");
    const std::string object_class = r.string("Object class");
    if (object_class.rfind("TextGrid", 0) != 0) r.fail("Object class is \"" + object_class + "\", expected \"TextGrid\"");

    TextGrid g;
    g.xmin = r.number("xmin");
    g.xmax = r.number("xmax");
    if (g.xmax < g.xmin) r.fail("xmax is before xmin");
    std::int64_t tiers = 0;
    if (r.peek() && r.peek()->kind == Token::Flag) {
        const std::string flag = r.flag();
        if (flag == "exists") tiers = r.count("number of tiers", 5);
        else if (flag != "absent") r.fail("unknown flag <" + flag + ">");
    } else {
        tiers = r.count("number of tiers", 5);  // some writers leave out the flag
    }
    for (std::int64_t k = 0; k < tiers; ++k) {
        const std::string cls = r.string("tier class");
        const std::string tier_name = r.string("tier name");
        r.number("tier xmin");
        r.number("tier xmax");
        if (cls == "IntervalTier") {
            TextGridTier tier{tier_name, {}};
            const auto n = r.count("number of intervals", 3);
            tier.intervals.reserve(static_cast<size_t>(n));
            for (std::int64_t i = 0; i < n; ++i) {
                Segment seg;
                seg.start_s = r.number("interval xmin");
                seg.end_s = r.number("interval xmax");
                if (seg.end_s < seg.start_s)
                    r.fail("tier \"" + tier_name + "\" interval " + std::to_string(i + 1) + " ends before it starts");
                seg.label = r.string("interval text");
                tier.intervals.push_back(std::move(seg));
            }
            g.tiers.push_back(std::move(tier));
        } else if (cls == "TextTier") {
            const auto n = r.count("number of points", 2);
            for (std::int64_t i = 0; i < n; ++i) {
                r.number("point time");
                r.string("point mark");
            }
            g.warnings.push_back(name.string() + ": point tier \"" + tier_name + "\" (" + std::to_string(n) +
                                 " points) skipped");
        } else {
            r.fail("unknown tier class \"" + cls + "\"");
        }
    }
    return g;
}

TextGrid read_textgrid(const std::filesystem::path& path) {
    require_not_folder(path);
    std::ifstream in(path, std::ios::binary);
    if (!in) throw IoError(path, "cannot open for reading");
    std::ostringstream ss;
    ss << in.rdbuf();
    if (in.bad()) throw IoError(path, "read failed");
    return parse_textgrid(ss.str(), path);
}

void write_textgrid(const std::filesystem::path& path, const TextGrid& grid) {
    std::string s;
    s += "File type = \"ooTextFile\"\nObject class = \"TextGrid\"\n\n";
    s += "xmin = ", put_number(s, grid.xmin), s += " \n";
    s += "xmax = ", put_number(s, grid.xmax), s += " \n";
    if (grid.tiers.empty()) {
        s += "tiers? <absent> \n";
    } else {
        s += "tiers? <exists> \nsize = " + std::to_string(grid.tiers.size()) + " \nitem []: \n";
    }
    for (size_t k = 0; k < grid.tiers.size(); ++k) {
        const auto& t = grid.tiers[k];
        for (size_t i = 0; i < t.intervals.size(); ++i) {
            const auto& iv = t.intervals[i];
            if (!std::isfinite(iv.start_s) || !std::isfinite(iv.end_s) || iv.end_s < iv.start_s)
                throw Error("write_textgrid " + path.string() + ": tier \"" + t.name + "\" interval " +
                            std::to_string(i + 1) + " is not a valid time range");
        }
        const double txmin = t.intervals.empty() ? grid.xmin : std::min(grid.xmin, t.intervals.front().start_s);
        const double txmax = t.intervals.empty() ? grid.xmax : std::max(grid.xmax, t.intervals.back().end_s);
        s += "    item [" + std::to_string(k + 1) + "]:\n";
        s += "        class = \"IntervalTier\" \n";
        s += "        name = ", put_string(s, t.name), s += " \n";
        s += "        xmin = ", put_number(s, txmin), s += " \n";
        s += "        xmax = ", put_number(s, txmax), s += " \n";
        s += "        intervals: size = " + std::to_string(t.intervals.size()) + " \n";
        for (size_t i = 0; i < t.intervals.size(); ++i) {
            const auto& iv = t.intervals[i];
            s += "        intervals [" + std::to_string(i + 1) + "]:\n";
            s += "            xmin = ", put_number(s, iv.start_s), s += " \n";
            s += "            xmax = ", put_number(s, iv.end_s), s += " \n";
            s += "            text = ", put_string(s, iv.label), s += " \n";
        }
    }
    std::ofstream out(path, std::ios::binary);
    if (!out) throw IoError(path, "cannot open for writing");
    out.write(s.data(), static_cast<std::streamsize>(s.size()));
    if (!out) throw IoError(path, "write failed");
}

TextGrid textgrid_from_segments(const std::vector<PhoneSegment>& phones, const std::vector<WordSegment>& words,
                                double xmax) {
    TextGrid g;
    g.xmin = 0;
    g.xmax = xmax;
    for (const auto* segs : {&phones, &words})
        for (const auto& s : *segs) g.xmax = std::max(g.xmax, s.end_s);
    g.tiers.push_back(tier_from_segments("phones", phones, g.xmax));
    g.tiers.push_back(tier_from_segments("words", words, g.xmax));
    return g;
}

std::vector<Segment> labelled_segments(const TextGridTier& tier) {
    std::vector<Segment> out;
    for (const auto& iv : tier.intervals) {
        std::string label = trim(iv.label);
        if (!label.empty()) out.push_back({std::move(label), iv.start_s, iv.end_s});
    }
    std::stable_sort(out.begin(), out.end(), [](const Segment& a, const Segment& b) { return a.start_s < b.start_s; });
    return out;
}

}  // namespace mofrag::replay
