// The frame-time table (NAME.video.json): which mocap frame each video frame belongs to.
#include <algorithm>
#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "core/error.h"
#include "hardware/video.h"

namespace mofrag::hardware {

namespace {

namespace fs = std::filesystem;

std::string relative_to_folder(const fs::path& file, const fs::path& table_path) {
    std::error_code ec;
    const fs::path f = fs::absolute(file, ec).lexically_normal();
    const fs::path folder = fs::absolute(table_path, ec).lexically_normal().parent_path();
    const fs::path rel = f.lexically_relative(folder);
    return rel.empty() ? f.string() : rel.string();
}

}  // namespace

VideoFrameTable frame_table(const VideoRecordResult& video, const MocapTimeline& mocap, const fs::path& table_path) {
    if (!(mocap.rate_hz > 0) || !std::isfinite(mocap.rate_hz) || mocap.frame_count <= 0)
        throw UsageError("a frame-time table needs a take with frames and a rate");
    if (video.file.empty() || video.frames_written == 0) throw UsageError("a frame-time table needs a video with frames");
    VideoFrameTable t;
    t.video = relative_to_folder(video.file, table_path);
    t.source = video.source.source;
    t.format = video.source.format;
    t.width = video.source.width;
    t.height = video.source.height;
    t.fps_nominal = video.fps;
    t.frames_captured = video.frames_captured;
    t.frames_written = video.frames_written;
    t.frames_dropped = video.frames_dropped;
    t.mocap_rate_hz = mocap.rate_hz;
    t.mocap_first_frame = mocap.first_frame;
    t.frames.reserve(video.times_s.size());
    for (std::size_t k = 0; k < video.times_s.size(); ++k) {
        const double time_s = video.times_s[k] - mocap.first_frame_time_s;
        const double slot = std::round(time_s * mocap.rate_hz);
        const std::int64_t i = std::isfinite(slot) ? static_cast<std::int64_t>(
                                                         std::clamp(slot, 0.0, static_cast<double>(mocap.frame_count - 1)))
                                                   : 0;
        t.frames.push_back({static_cast<std::int64_t>(k), time_s, mocap.first_frame + i});
    }
    return t;
}

void write_frame_table(const fs::path& path, const VideoFrameTable& t) {
    using nlohmann::json;
    auto str = [](const std::string& s) { return json(s).dump(-1, ' ', false, json::error_handler_t::replace); };
    auto num = [](double v) { return json(v).dump(); };
    std::ostringstream o;
    // Fields in the documented order, one row of the table per line.
    o << "{\n  \"version\": " << t.version << ",\n  \"video\": " << str(t.video) << ",\n  \"source\": " << str(t.source)
      << ",\n  \"format\": " << str(t.format) << ",\n  \"width\": " << t.width << ",\n  \"height\": " << t.height
      << ",\n  \"fps_nominal\": " << num(t.fps_nominal) << ",\n  \"frames_captured\": " << t.frames_captured
      << ",\n  \"frames_written\": " << t.frames_written << ",\n  \"frames_dropped\": " << t.frames_dropped
      << ",\n  \"mocap_rate_hz\": " << num(t.mocap_rate_hz) << ",\n  \"mocap_first_frame\": " << t.mocap_first_frame
      << ",\n  \"frames\": [";
    for (std::size_t k = 0; k < t.frames.size(); ++k)
        o << (k ? ",\n    [" : "\n    [") << t.frames[k].video_frame << ", " << num(t.frames[k].time_s) << ", "
          << t.frames[k].mocap_frame << "]";
    o << (t.frames.empty() ? "]\n}\n" : "\n  ]\n}\n");
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    if (!out) throw IoError(path, "cannot write the frame-time table");
    const std::string text = o.str();
    out.write(text.data(), static_cast<std::streamsize>(text.size()));
    out.close();
    if (!out) throw IoError(path, "cannot write the frame-time table (disk full?)");
}

void write_frame_table(const fs::path& path, const VideoRecordResult& video, const MocapTimeline& mocap) {
    write_frame_table(path, frame_table(video, mocap, path));
}

VideoFrameTable parse_frame_table(std::string_view json_text, const std::string& name) {
    using nlohmann::json;
    json j;
    try {
        j = json::parse(json_text);
    } catch (const json::parse_error& e) {
        throw FormatError(name, static_cast<std::int64_t>(e.byte), std::string("not valid JSON: ") + e.what());
    } catch (const json::exception& e) {
        throw FormatError(name, std::string("not valid JSON: ") + e.what());
    }
    auto bad = [&](const std::string& what) { return FormatError(name, "frame-time table: " + what); };
    if (!j.is_object()) throw bad("not a JSON object");
    auto field = [&](const char* key) -> const json& {
        auto it = j.find(key);
        if (it == j.end()) throw bad(std::string("\"") + key + "\" is missing");
        return *it;
    };
    auto integer = [&](const char* key, std::int64_t min) {
        const json& v = field(key);
        if (!v.is_number_integer() || v.get<std::int64_t>() < min)
            throw bad(std::string("\"") + key + "\" must be an integer ≥ " + std::to_string(min));
        return v.get<std::int64_t>();
    };
    auto positive = [&](const char* key) {
        const json& v = field(key);
        if (!v.is_number() || !(v.get<double>() > 0) || !std::isfinite(v.get<double>()))
            throw bad(std::string("\"") + key + "\" must be a number > 0");
        return v.get<double>();
    };
    auto text = [&](const char* key, bool nonempty) {
        const json& v = field(key);
        if (!v.is_string() || (nonempty && v.get<std::string>().empty()))
            throw bad(std::string("\"") + key + "\" must be a" + (nonempty ? " non-empty" : "") + " string");
        return v.get<std::string>();
    };
    VideoFrameTable t;
    {
        const json& v = field("version");
        if (!v.is_number_integer() || v.get<std::int64_t>() != 1) throw bad("\"version\" must be 1 (this mofrag reads version 1)");
    }
    t.video = text("video", true);
    t.source = text("source", false);
    t.format = text("format", false);
    const std::int64_t w = integer("width", 1), h = integer("height", 1);
    if (w > 65535 || h > 65535) throw bad("\"width\" and \"height\" must be at most 65535");
    t.width = static_cast<int>(w);
    t.height = static_cast<int>(h);
    t.fps_nominal = positive("fps_nominal");
    t.frames_captured = integer("frames_captured", 0);
    t.frames_written = integer("frames_written", 0);
    t.frames_dropped = integer("frames_dropped", 0);
    if (t.frames_captured != t.frames_written + t.frames_dropped)
        throw bad("\"frames_captured\" (" + std::to_string(t.frames_captured) + ") must be frames_written + frames_dropped (" +
                  std::to_string(t.frames_written + t.frames_dropped) + ")");
    t.mocap_rate_hz = positive("mocap_rate_hz");
    {
        const json& v = field("mocap_first_frame");
        if (!v.is_number_integer()) throw bad("\"mocap_first_frame\" must be an integer");
        t.mocap_first_frame = v.get<std::int64_t>();
    }
    const json& rows = field("frames");
    if (!rows.is_array()) throw bad("\"frames\" must be an array of [video_frame, time_s, mocap_frame]");
    if (static_cast<std::int64_t>(rows.size()) != t.frames_written)
        throw bad("\"frames\" has " + std::to_string(rows.size()) + " rows, frames_written says " +
                  std::to_string(t.frames_written));
    t.frames.reserve(rows.size());
    for (std::size_t k = 0; k < rows.size(); ++k) {
        const json& r = rows[k];
        const std::string at = "frames[" + std::to_string(k) + "]";
        if (!r.is_array() || r.size() != 3 || !r[0].is_number_integer() || !r[1].is_number() || !r[2].is_number_integer())
            throw bad(at + " must be [video_frame, time_s, mocap_frame] (integer, number, integer)");
        VideoFrameTime row{r[0].get<std::int64_t>(), r[1].get<double>(), r[2].get<std::int64_t>()};
        if (row.video_frame != static_cast<std::int64_t>(k))
            throw bad(at + ": video_frame is " + std::to_string(row.video_frame) + ", expected " + std::to_string(k));
        if (!std::isfinite(row.time_s)) throw bad(at + ": time_s is not a finite number");
        if (k > 0 && row.time_s < t.frames.back().time_s) throw bad(at + ": time_s goes back in time");
        if (row.mocap_frame < t.mocap_first_frame)
            throw bad(at + ": mocap_frame " + std::to_string(row.mocap_frame) + " is before mocap_first_frame " +
                      std::to_string(t.mocap_first_frame));
        if (k > 0 && row.mocap_frame < t.frames.back().mocap_frame) throw bad(at + ": mocap_frame goes back");
        t.frames.push_back(row);
    }
    return t;
}

VideoFrameTable read_frame_table(const fs::path& path) {
    std::error_code ec;
    if (fs::is_directory(path, ec)) throw IoError(path, "is a folder, expected a frame-time table");
    std::ifstream in(path, std::ios::binary);
    if (!in) throw IoError(path, "cannot open the frame-time table");
    std::ostringstream ss;
    ss << in.rdbuf();
    return parse_frame_table(ss.str(), path.string());
}

}  // namespace mofrag::hardware
