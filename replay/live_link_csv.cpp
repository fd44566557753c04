#include "replay/live_link_csv.h"

#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>

#include "core/error.h"
#include "replay/file_write.h"

namespace mofrag::replay {

namespace {

std::vector<std::string> split(const std::string& line) {
    std::vector<std::string> out;
    std::string cell;
    std::istringstream in(line);
    while (std::getline(in, cell, ',')) {
        while (!cell.empty() && (cell.back() == '\r' || cell.back() == ' ')) cell.pop_back();
        while (!cell.empty() && cell.front() == ' ') cell.erase(cell.begin());
        out.push_back(cell);
    }
    return out;
}

std::string timecode(double t, double rate_hz) {
    if (!(t >= 0)) t = 0;
    const double frames = t * rate_hz;
    const auto whole = static_cast<long long>(std::floor(frames + 1e-9));
    const double frac = std::max(0.0, frames - static_cast<double>(whole));
    const auto per_second = static_cast<long long>(std::llround(rate_hz));
    const long long s = per_second > 0 ? whole / per_second : 0;
    const long long ff = per_second > 0 ? whole % per_second : 0;
    char buf[48];
    std::snprintf(buf, sizeof buf, "%02lld:%02lld:%02lld:%02lld.%03d", (s / 3600) % 24, (s / 60) % 60, s % 60, ff,
                  std::min(999, static_cast<int>(std::lround(frac * 1000))));
    return buf;
}

// Seconds of "HH:MM:SS:FF[.fff]" at rate_hz; false if malformed.
bool parse_time(const std::string& s, double rate_hz, double* t) {
    int h = 0, m = 0, sec = 0, ff = 0;
    double frac = 0;
    char sep = 0;
    int n = 0;
    if (std::sscanf(s.c_str(), "%d:%d:%d%c%d%n", &h, &m, &sec, &sep, &ff, &n) < 5 || (sep != ':' && sep != ';')) return false;
    if (static_cast<size_t>(n) < s.size()) {
        if (s[static_cast<size_t>(n)] != '.') return false;
        const char* from = s.c_str() + n;  // ".fff": strtod reads the fraction as it stands
        char* end = nullptr;
        frac = std::strtod(from, &end);
        if (end == from || *end) return false;
    }
    *t = h * 3600.0 + m * 60.0 + sec + (ff + frac) / rate_hz;
    return true;
}

}  // namespace

void write_live_link_csv(const std::filesystem::path& path, const std::vector<FaceWeights>& frames, double rate_hz) {
    if (!(rate_hz > 0)) throw IoError(path, "the frame rate must be positive");
    std::string out = "Timecode,BlendShapeCount";
    for (auto n : kArkitShapeNames) {
        out += ',';
        out += n;
    }
    for (auto n : kLiveLinkAngleNames) {
        out += ',';
        out += n;
    }
    out += '\n';
    char num[32];
    for (const FaceWeights& w : frames) {
        out += timecode(w.time_s, rate_hz);
        out += ',';
        out += std::to_string(kLiveLinkValueCount);
        for (float v : live_link_values(w)) {
            std::snprintf(num, sizeof num, ",%.6g", static_cast<double>(v));
            out += num;
        }
        out += '\n';
    }
    replace_file_bytes(path, out);
}

std::vector<FaceWeights> read_live_link_csv(const std::filesystem::path& path, double rate_hz) {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw IoError(path, "cannot open for reading");
    std::string line;
    if (!std::getline(in, line)) throw FormatError(path, "empty file (no header line)");
    if (line.size() >= 3 && line.compare(0, 3, "\xEF\xBB\xBF") == 0) line.erase(0, 3);
    const std::vector<std::string> header = split(line);
    int time_col = -1;
    std::vector<int> value_of(header.size(), -1);  // column -> Live Link value index
    int shape_cols = 0;
    for (size_t c = 0; c < header.size(); ++c) {
        if (header[c] == "Timecode") time_col = static_cast<int>(c);
        else if (const auto i = arkit_shape_index(header[c])) value_of[c] = *i, ++shape_cols;
        else
            for (size_t k = 0; k < kLiveLinkAngleNames.size(); ++k)
                if (header[c] == kLiveLinkAngleNames[k]) value_of[c] = kArkitShapeCount + static_cast<int>(k);
    }
    if (time_col < 0) throw FormatError(path, "line 1: no Timecode column (not a Live Link Face CSV)");
    if (shape_cols == 0) throw FormatError(path, "line 1: no ARKit shape column (not a Live Link Face CSV)");
    std::vector<FaceWeights> out;
    double t0 = 0;
    for (int lineno = 2; std::getline(in, line); ++lineno) {
        if (line.empty() || line == "\r") continue;
        const std::vector<std::string> cells = split(line);
        if (cells.size() < header.size())
            throw FormatError(path, "line " + std::to_string(lineno) + ": " + std::to_string(cells.size()) + " cells, the header has " +
                                        std::to_string(header.size()));
        FaceWeights w;
        double t = 0;
        if (!parse_time(cells[static_cast<size_t>(time_col)], rate_hz, &t))
            throw FormatError(path, "line " + std::to_string(lineno) + ": timecode '" + cells[static_cast<size_t>(time_col)] +
                                        "' is not HH:MM:SS:FF.fff");
        if (out.empty()) t0 = t;
        w.time_s = t - t0;
        w.frame = static_cast<std::int64_t>(out.size());
        for (size_t c = 0; c < header.size(); ++c) {
            if (value_of[c] < 0) continue;
            char* end = nullptr;
            const double v = std::strtod(cells[c].c_str(), &end);
            if (cells[c].empty() || *end || !std::isfinite(v))
                throw FormatError(path, "line " + std::to_string(lineno) + ": " + header[c] + " is '" + cells[c] + "', not a number");
            const int k = value_of[c];
            if (k < kArkitShapeCount) w.shapes[static_cast<size_t>(k)] = static_cast<float>(v);
            else if (k < 55) w.head_ypr_rad[k - 52] = v;
            else if (k < 58) w.left_eye_ypr_rad[k - 55] = v;
            else w.right_eye_ypr_rad[k - 58] = v;
        }
        out.push_back(w);
    }
    return out;
}

}  // namespace mofrag::replay
