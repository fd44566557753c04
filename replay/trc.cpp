#include "replay/trc.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <sstream>

#include "core/error.h"
#include "replay/utf8.h"

namespace mofrag::replay {

namespace {

std::string trim(const std::string& s) {
    size_t b = 0, e = s.size();
    while (b < e && (s[b] == ' ' || s[b] == '\t' || s[b] == '\r')) ++b;
    while (e > b && (s[e - 1] == ' ' || s[e - 1] == '\t' || s[e - 1] == '\r')) --e;
    return s.substr(b, e - b);
}

std::vector<std::string> split(const std::string& line, bool tabs) {
    std::vector<std::string> out;
    if (tabs) {
        size_t start = 0;
        for (;;) {
            const size_t t = line.find('\t', start);
            out.push_back(trim(line.substr(start, t == std::string::npos ? std::string::npos : t - start)));
            if (t == std::string::npos) break;
            start = t + 1;
        }
    } else {
        std::istringstream in(line);
        std::string f;
        while (in >> f) out.push_back(f);
    }
    return out;
}

bool number(const std::string& s, double& v) {
    if (s.empty()) return false;
    const char* b = s.data();
    const char* e = s.data() + s.size();
    if (*b == '+') ++b;
    auto r = std::from_chars(b, e, v);
    return r.ec == std::errc() && r.ptr == e;
}

void put(std::string& s, double x) {
    char buf[32];
    auto r = std::to_chars(buf, buf + sizeof buf, x);
    s.append(buf, r.ptr);
}

}  // namespace

Take read_trc(const std::filesystem::path& path) {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw IoError(path, "cannot open for reading");
    std::vector<std::string> lines;
    std::string line;
    while (std::getline(in, line)) {
        if (!line.empty() && line.back() == '\r') line.pop_back();
        lines.push_back(std::move(line));
    }
    if (in.bad()) throw IoError(path, "read failed");
    auto fail = [&](size_t line_index, const std::string& what) -> FormatError {
        return FormatError(path, "line " + std::to_string(line_index + 1) + ": " + what);
    };
    if (lines.empty()) throw FormatError(path, 0, "empty file");
    if (lines[0].rfind("PathFileType", 0) != 0) throw fail(0, "not a TRC file (no PathFileType header)");
    if (lines.size() < 5) throw fail(lines.size() - 1, "file ends inside the 5-line TRC header");

    // Tab-separated as written by Motion Analysis and OpenSim; a file without any tab in its
    // header is read as white-space separated (then empty cells cannot be told apart).
    const bool tabs = lines[1].find('\t') != std::string::npos;
    const auto keys = split(lines[1], tabs);
    const auto values = split(lines[2], tabs);
    std::map<std::string, std::string> header;
    for (size_t i = 0; i < keys.size() && i < values.size(); ++i)
        if (!keys[i].empty()) header[keys[i]] = values[i];
    auto header_number = [&](const char* key, bool required, double fallback) {
        auto it = header.find(key);
        if (it == header.end()) {
            if (required) throw fail(1, std::string("header has no ") + key);
            return fallback;
        }
        double v = 0;
        if (!number(it->second, v) || !std::isfinite(v))
            throw fail(2, std::string(key) + " is \"" + it->second + "\", not a number");
        return v;
    };
    Take take;
    take.rate_hz = header_number("DataRate", true, 0);
    if (!(take.rate_hz > 0)) throw fail(2, "DataRate must be > 0");
    const double num_frames = header_number("NumFrames", true, 0);
    const double num_markers = header_number("NumMarkers", true, 0);
    if (num_frames < 0 || num_frames != std::floor(num_frames)) throw fail(2, "NumFrames must be a non-negative integer");
    if (num_markers < 0 || num_markers != std::floor(num_markers)) throw fail(2, "NumMarkers must be a non-negative integer");
    // Names and units are 8-bit text from whatever code page the writer used: UTF-8 kept,
    // anything else read as Latin-1 so that every consumer gets UTF-8.
    bool recoded = false;
    auto text = [&recoded](const std::string& raw) {
        bool r = false;
        std::string s = utf8_or_latin1(raw, &r);
        recoded = recoded || r;
        return s;
    };
    if (auto it = header.find("Units"); it != header.end() && !it->second.empty()) take.units = text(it->second);
    header_number("CameraRate", false, take.rate_hz);  // checked, not kept
    const double orig_start = header_number("OrigDataStartFrame", false, 1);

    const auto names = split(lines[3], tabs);
    // Bounded by the names row: no allocation from a header value alone.
    if (num_markers > static_cast<double>(names.size()))
        throw fail(3, "NumMarkers is " + std::to_string(static_cast<long long>(num_markers)) + " but the names row has " +
                          std::to_string(names.size()) + " cells");
    const int m = static_cast<int>(num_markers);
    std::vector<std::string> labels;
    for (int k = 0; k < m; ++k) {
        const size_t col = tabs ? 2 + 3 * static_cast<size_t>(k) : 2 + static_cast<size_t>(k);
        if (col >= names.size() || names[col].empty())
            throw fail(3, "no name for marker " + std::to_string(k + 1) + " of " + std::to_string(m));
        labels.push_back(text(names[col]));
    }
    if (recoded) std::fprintf(stderr, "mofrag: warning: %s: marker names or units are not UTF-8 text; read as Latin-1\n", path.c_str());
    for (const auto& n : labels)
        if (!take.layout.add({n, MarkerGroup::Other, std::nullopt})) throw fail(3, "duplicate marker name \"" + n + "\"");

    take.frames.reserve(std::min<size_t>(static_cast<size_t>(num_frames), lines.size()));
    for (size_t li = 5; li < lines.size(); ++li) {
        if (trim(lines[li]).empty()) continue;
        const auto cells = split(lines[li], tabs);
        double frame_no = 0, time = 0;
        if (!number(cells[0], frame_no) || frame_no != std::floor(frame_no))
            throw fail(li, "frame number \"" + cells[0] + "\" is not an integer");
        if (cells.size() < 2 || !number(cells[1], time)) throw fail(li, "no time in the second column");
        if (cells.size() > 2 + 3 * static_cast<size_t>(m) && tabs) {
            // Extra trailing empty cells are common; extra values are not.
            for (size_t c = 2 + 3 * static_cast<size_t>(m); c < cells.size(); ++c)
                if (!cells[c].empty()) throw fail(li, "more values than 3 × NumMarkers");
        }
        MarkerFrame f(m);
        f.index = static_cast<std::int64_t>(frame_no);
        f.source_time_s = time;
        f.receive_time_s = time;
        for (int k = 0; k < m; ++k) {
            double xyz[3];
            int present = 0;
            for (int d = 0; d < 3; ++d) {
                const size_t c = 2 + 3 * static_cast<size_t>(k) + static_cast<size_t>(d);
                if (c >= cells.size() || cells[c].empty()) continue;
                if (!number(cells[c], xyz[d]))
                    throw fail(li, "marker " + labels[static_cast<size_t>(k)] + ": \"" + cells[c] + "\" is not a number");
                ++present;
            }
            // A gap is an empty cell; some writers put NaN there instead.
            if (present == 3 && std::isfinite(xyz[0]) && std::isfinite(xyz[1]) && std::isfinite(xyz[2]))
                f.set(k, Eigen::Vector3d(xyz[0], xyz[1], xyz[2]));
        }
        take.frames.push_back(std::move(f));
    }
    if (static_cast<double>(take.frames.size()) != num_frames)
        throw FormatError(path, "NumFrames says " + std::to_string(static_cast<long long>(num_frames)) + " but " +
                                    std::to_string(take.frames.size()) + " frame rows follow" +
                                    (static_cast<double>(take.frames.size()) < num_frames ? " (truncated?)" : ""));
    take.first_frame = take.frames.empty() ? static_cast<std::int64_t>(orig_start) : take.frames.front().index;
    return take;
}

void write_trc(const std::filesystem::path& path, const Take& take) {
    if (!(take.rate_hz > 0) || !std::isfinite(take.rate_hz))
        throw Error("write_trc " + path.string() + ": take has no frame rate");
    const int m = take.marker_count();
    for (const auto& mk : take.layout.markers())
        if (mk.name.empty() || mk.name.find_first_of("\t\r\n") != std::string::npos)
            throw Error("write_trc " + path.string() + ": marker name \"" + mk.name + "\" is empty or holds a tab/newline");
    std::string s;
    s += "PathFileType\t4\t(X/Y/Z)\t" + path.filename().string() + "\n";
    s += "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames\n";
    put(s, take.rate_hz), s += '\t', put(s, take.rate_hz);
    s += '\t' + std::to_string(take.frames.size()) + '\t' + std::to_string(m) + '\t' + take.units + '\t';
    put(s, take.rate_hz);
    s += '\t' + std::to_string(take.first_frame) + '\t' + std::to_string(take.frames.size()) + '\n';
    s += "Frame#\tTime";
    for (const auto& mk : take.layout.markers()) s += '\t' + mk.name + "\t\t";
    s += "\n\t";
    for (int k = 1; k <= m; ++k) {
        const std::string i = std::to_string(k);
        s += "\tX" + i + "\tY" + i + "\tZ" + i;
    }
    s += "\n\n";
    for (size_t r = 0; r < take.frames.size(); ++r) {
        const auto& f = take.frames[r];
        if (f.size() != m)
            throw Error("write_trc " + path.string() + ": frame " + std::to_string(r) + " has " + std::to_string(f.size()) +
                        " markers, the layout " + std::to_string(m));
        // Frames are numbered from the take's first frame in row order; time from the first frame.
        s += std::to_string(take.first_frame + static_cast<std::int64_t>(r)) + '\t';
        put(s, static_cast<double>(r) / take.rate_hz);
        for (int k = 0; k < m; ++k) {
            const bool ok = f.valid(k) && f.P.row(k).allFinite();
            for (int d = 0; d < 3; ++d) {
                s += '\t';
                if (ok) put(s, f.P(k, d));
            }
        }
        s += '\n';
    }
    std::ofstream out(path, std::ios::binary);
    if (!out) throw IoError(path, "cannot open for writing");
    out.write(s.data(), static_cast<std::streamsize>(s.size()));
    if (!out) throw IoError(path, "write failed");
}

}  // namespace mofrag::replay
