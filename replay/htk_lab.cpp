#include "replay/htk_lab.h"

#include <charconv>
#include <cmath>
#include <fstream>
#include <sstream>

#include "core/error.h"

namespace mofrag::replay {

namespace {

std::vector<std::string> fields(const std::string& line) {
    std::vector<std::string> out;
    std::istringstream in(line);
    std::string f;
    while (in >> f) out.push_back(f);
    return out;
}

bool parse_double(const std::string& s, double& v) {
    const char* b = s.data();
    const char* e = s.data() + s.size();
    if (b != e && *b == '+') ++b;
    auto r = std::from_chars(b, e, v);
    return r.ec == std::errc() && r.ptr == e && std::isfinite(v);
}

bool parse_int(const std::string& s, long long& v) {
    auto r = std::from_chars(s.data(), s.data() + s.size(), v);
    return r.ec == std::errc() && r.ptr == s.data() + s.size();
}

std::string rest_from(const std::vector<std::string>& f, size_t first) {
    std::string s;
    for (size_t i = first; i < f.size(); ++i) s += (i > first ? " " : "") + f[i];
    return s;
}

}  // namespace

std::vector<Segment> read_lab(const std::filesystem::path& path) {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw IoError(path, "cannot open for reading");
    std::vector<std::string> lines;
    std::string line;
    while (std::getline(in, line)) {
        if (!line.empty() && line.back() == '\r') line.pop_back();
        lines.push_back(line);
    }
    if (in.bad()) throw IoError(path, "read failed");

    // xwaves / Festival: optional header lines up to a line holding only "#".
    size_t hash = lines.size();
    for (size_t i = 0; i < lines.size(); ++i) {
        const auto f = fields(lines[i]);
        if (f.size() == 1 && f[0] == "#") {
            hash = i;
            break;
        }
    }
    std::vector<Segment> out;
    if (hash < lines.size()) {
        double t = 0;
        for (size_t i = hash + 1; i < lines.size(); ++i) {
            const auto f = fields(lines[i]);
            if (f.empty()) continue;
            double end = 0;
            if (!parse_double(f[0], end))
                throw FormatError(path, "line " + std::to_string(i + 1) + ": expected `end_time colour label`, found \"" +
                                            lines[i] + "\"");
            // `end colour label`; a label may be missing (an unlabelled stretch) and may have a
            // trailing `;` field separator.
            std::string label = f.size() >= 3 ? rest_from(f, 2) : "";
            while (!label.empty() && (label.back() == ';' || label.back() == ' ')) label.pop_back();
            if (end < t)
                throw FormatError(path, "line " + std::to_string(i + 1) + ": end time " + f[0] +
                                            " is before the previous one");
            if (end > t) out.push_back({label, t, end});
            t = end;
        }
        return out;
    }

    // HTK: `[start [end]] label [score] [aux...]` in 100 ns units; "///" starts an alternative
    // transcription, of which only the first is read.
    constexpr double kUnit = 1e-7;
    for (size_t i = 0; i < lines.size(); ++i) {
        const auto f = fields(lines[i]);
        if (f.empty()) continue;
        if (f[0] == "///") break;
        const std::string where = "line " + std::to_string(i + 1) + ": ";
        long long a = 0, b = 0;
        if (f.size() >= 3 && parse_int(f[0], a) && parse_int(f[1], b)) {
            if (a < 0 || b < a)
                throw FormatError(path, where + "times " + f[0] + " " + f[1] + " are not an interval");
            out.push_back({f[2], static_cast<double>(a) * kUnit, static_cast<double>(b) * kUnit});
        } else if (f.size() >= 2 && parse_int(f[0], a)) {
            // start time only: ends where the next one starts (fixed below)
            if (a < 0) throw FormatError(path, where + "negative time " + f[0]);
            out.push_back({f[1], static_cast<double>(a) * kUnit, -1});
        } else if (parse_int(f[0], a) && f.size() == 1) {
            throw FormatError(path, where + "a time without a label");
        } else {
            double x = 0;
            if (parse_double(f[0], x))
                throw FormatError(path, where + "HTK times are integers in 100 ns units, found \"" + f[0] + "\"");
            // label only: no timing; not usable as a segment
            throw FormatError(path, where + "no times for label \"" + f[0] + "\"");
        }
    }
    for (size_t i = 0; i < out.size(); ++i)
        if (out[i].end_s < 0) {
            if (i + 1 >= out.size()) throw FormatError(path, "last label \"" + out[i].label + "\" has no end time");
            out[i].end_s = out[i + 1].start_s;
        }
    if (out.empty() && !lines.empty()) {
        bool any = false;
        for (const auto& l : lines) any = any || !fields(l).empty();
        if (any) throw FormatError(path, "no labels found");
    }
    return out;
}

void write_htk_lab(const std::filesystem::path& path, const std::vector<Segment>& segments) {
    std::string s;
    for (size_t i = 0; i < segments.size(); ++i) {
        const auto& seg = segments[i];
        if (!std::isfinite(seg.start_s) || !std::isfinite(seg.end_s) || seg.end_s < seg.start_s || seg.start_s < 0)
            throw Error("write_htk_lab " + path.string() + ": segment " + std::to_string(i + 1) + " (" + seg.label +
                        ") is not a valid time range");
        if (seg.label.empty() || seg.label.find_first_of(" \t\r\n") != std::string::npos)
            throw Error("write_htk_lab " + path.string() + ": segment " + std::to_string(i + 1) + " label \"" +
                        seg.label + "\" is empty or contains white space");
        s += std::to_string(std::llround(seg.start_s * 1e7)) + ' ' + std::to_string(std::llround(seg.end_s * 1e7)) +
             ' ' + seg.label + '\n';
    }
    std::ofstream out(path, std::ios::binary);
    if (!out) throw IoError(path, "cannot open for writing");
    out.write(s.data(), static_cast<std::streamsize>(s.size()));
    if (!out) throw IoError(path, "write failed");
}

}  // namespace mofrag::replay
