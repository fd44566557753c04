#include "replay/video_table.h"

#include <cmath>
#include <cstdint>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>

#include "core/error.h"
#include "replay/json_file.h"

namespace mofrag::replay {

namespace fs = std::filesystem;

namespace {

constexpr auto kInt64Max = static_cast<std::uint64_t>(std::numeric_limits<std::int64_t>::max());

// Field readers: each names the field and what it should be in its one-line error.
class Fields {
public:
    Fields(const fs::path& path, const nlohmann::json& j) : path_(path), j_(j) {}

    const nlohmann::json& at(const char* name) const {
        const auto it = j_.find(name);
        if (it == j_.end()) throw FormatError(path_, std::string("missing field \"") + name + "\"");
        return *it;
    }
    std::string text(const char* name) const {
        const auto& v = at(name);
        if (!v.is_string()) throw FormatError(path_, std::string("\"") + name + "\" must be a string");
        return v.get<std::string>();
    }
    std::int64_t integer(const char* name, std::int64_t min,
                         std::int64_t max = std::numeric_limits<std::int64_t>::max()) const {
        const auto& v = at(name);
        if (!v.is_number_integer() || (v.is_number_unsigned() && v.get<std::uint64_t>() > kInt64Max) ||
            v.get<std::int64_t>() < min || v.get<std::int64_t>() > max) {
            std::string range;
            if (max != std::numeric_limits<std::int64_t>::max())
                range = " in " + std::to_string(min) + ".." + std::to_string(max);
            else if (min != std::numeric_limits<std::int64_t>::min())
                range = " ≥ " + std::to_string(min);
            throw FormatError(path_, std::string("\"") + name + "\" must be an integer" + range);
        }
        return v.get<std::int64_t>();
    }
    double positive(const char* name) const {
        const auto& v = at(name);
        if (!v.is_number() || !(v.get<double>() > 0) || !std::isfinite(v.get<double>()))
            throw FormatError(path_, std::string("\"") + name + "\" must be a number > 0");
        return v.get<double>();
    }

private:
    const fs::path& path_;
    const nlohmann::json& j_;
};

bool is_int64(const nlohmann::json& v) {
    return v.is_number_integer() && !(v.is_number_unsigned() && v.get<std::uint64_t>() > kInt64Max);
}

VideoFrameTime row_at(const fs::path& path, const nlohmann::json& r, size_t i) {
    const std::string where = "frames[" + std::to_string(i) + "]";
    if (!r.is_array() || r.size() != 3 || !is_int64(r[0]) || !r[1].is_number() || !is_int64(r[2]))
        throw FormatError(path, where + ": expected [video_frame, time_s, mocap_frame] (integer, number, integer)");
    VideoFrameTime f;
    f.video_frame = r[0].get<std::int64_t>();
    f.time_s = r[1].get<double>();
    f.mocap_frame = r[2].get<std::int64_t>();
    if (f.video_frame < 0)
        throw FormatError(path, where + ": video frame " + std::to_string(f.video_frame) + " is negative");
    if (!std::isfinite(f.time_s)) throw FormatError(path, where + ": time_s is not finite");
    return f;
}

}  // namespace

VideoTable read_video_table(const fs::path& path) {
    const nlohmann::json j = read_json_file(path);
    if (!j.is_object()) throw FormatError(path, "expected a JSON object (a reference video's frame-time table)");
    const Fields f(path, j);
    const std::int64_t version = f.integer("version", 0);
    if (version != 1) throw FormatError(path, "version " + std::to_string(version) + " is not supported (expected 1)");
    VideoTable t;
    t.table = path;
    const std::string video = f.text("video");
    if (video.empty()) throw FormatError(path, "\"video\" is empty (expected the video's file name)");
    t.video = fs::path(video).is_absolute() ? fs::path(video) : path.parent_path() / video;
    t.source = f.text("source");
    t.format = f.text("format");
    t.width = static_cast<int>(f.integer("width", 1, 65535));
    t.height = static_cast<int>(f.integer("height", 1, 65535));
    t.fps_nominal = f.positive("fps_nominal");
    t.frames_captured = f.integer("frames_captured", 0);
    t.frames_written = f.integer("frames_written", 0);
    t.frames_dropped = f.integer("frames_dropped", 0);
    t.mocap_rate_hz = f.positive("mocap_rate_hz");
    t.mocap_first_frame = f.integer("mocap_first_frame", std::numeric_limits<std::int64_t>::min());
    const auto& rows = f.at("frames");
    if (!rows.is_array()) throw FormatError(path, "\"frames\" must be an array of [video_frame, time_s, mocap_frame]");
    if (rows.empty()) throw FormatError(path, "\"frames\" is empty: the table maps no video frame");
    t.frames.reserve(rows.size());
    for (size_t i = 0; i < rows.size(); ++i) {
        const VideoFrameTime r = row_at(path, rows[i], i);
        const std::string where = "frames[" + std::to_string(i) + "]";
        if (r.video_frame >= t.frames_written)
            throw FormatError(path, where + ": video frame " + std::to_string(r.video_frame) +
                                        " but frames_written is " + std::to_string(t.frames_written));
        if (!t.frames.empty()) {
            const VideoFrameTime& p = t.frames.back();
            if (r.video_frame <= p.video_frame)
                throw FormatError(path, where + ": video frame " + std::to_string(r.video_frame) + " after " +
                                            std::to_string(p.video_frame) + " (frames must be increasing)");
            // Equal times are kept: two frames delivered within one tick of a coarse clock.
            if (r.time_s < p.time_s)
                throw FormatError(path, where + ": time " + std::to_string(r.time_s) + " s after " +
                                            std::to_string(p.time_s) + " s (frames must be increasing)");
            if (r.mocap_frame < p.mocap_frame)
                throw FormatError(path, where + ": mocap frame " + std::to_string(r.mocap_frame) + " after " +
                                            std::to_string(p.mocap_frame) + " (frames must be increasing)");
        }
        t.frames.push_back(r);
    }
    return t;
}

void write_video_table(const fs::path& path, const VideoTable& t) {
    // Relative to the table's folder when the video lies in it (the usual case: side by side),
    // else absolute: read_video_table resolves it against that folder.
    std::error_code ec;
    const fs::path v = fs::absolute(t.video, ec).lexically_normal();
    const fs::path dir = fs::absolute(path, ec).lexically_normal().parent_path();
    const fs::path rel = v.lexically_relative(dir);
    const std::string video = !rel.empty() && *rel.begin() != ".." ? rel.string() : v.string();
    nlohmann::json rows = nlohmann::json::array();
    for (const VideoFrameTime& r : t.frames) rows.push_back({r.video_frame, r.time_s, r.mocap_frame});
    const nlohmann::json j{{"version", 1},
                           {"video", video},
                           {"source", t.source},
                           {"format", t.format},
                           {"width", t.width},
                           {"height", t.height},
                           {"fps_nominal", t.fps_nominal},
                           {"frames_captured", t.frames_captured},
                           {"frames_written", t.frames_written},
                           {"frames_dropped", t.frames_dropped},
                           {"mocap_rate_hz", t.mocap_rate_hz},
                           {"mocap_first_frame", t.mocap_first_frame},
                           {"frames", rows}};
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    if (!out) throw IoError(path, "cannot open for writing");
    out << j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace) << '\n';
    out.close();
    if (!out) throw IoError(path, "write failed");
}

fs::path video_table_path_for(const fs::path& take) {
    fs::path p = take;
    return p.replace_extension(".video.json");
}

}  // namespace mofrag::replay
