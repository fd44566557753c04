#include "replay/inspect.h"

#include <algorithm>
#include <cctype>
#include <cstdio>
#include <sstream>

#include "core/error.h"
#include "replay/json_file.h"
#include "replay/obj.h"
#include "replay/textgrid.h"
#include "replay/trc.h"
#include "replay/utf8.h"

namespace mofrag::replay {

namespace {

std::string lower_extension(const std::filesystem::path& path) {
    std::string ext = path.extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    return ext;
}

/// Warning lines name the file as given, in whatever bytes the path has.
std::vector<std::string> utf8_lines(std::vector<std::string> lines) {
    for (auto& l : lines) l = utf8_or_latin1(l);
    return lines;
}

nlohmann::json gaps_json(const Take& take) {
    nlohmann::json markers = nlohmann::json::array();
    std::int64_t total = 0;
    int with_gaps = 0;
    for (const MarkerGaps& g : marker_gaps(take)) {
        nlohmann::json ranges = nlohmann::json::array();
        for (const auto& [a, b] : g.ranges) ranges.push_back({a, b});
        markers.push_back({{"name", g.name}, {"count", g.ranges.size()}, {"longest", g.longest}, {"ranges", ranges}});
        total += static_cast<std::int64_t>(g.ranges.size());
        with_gaps += g.ranges.empty() ? 0 : 1;
    }
    return {{"count", total}, {"markers_with_gaps", with_gaps}, {"markers", markers}};
}

/// The keys every marker-file summary has (C3D and TRC).
nlohmann::json take_summary(const std::string& format, const Take& take) {
    nlohmann::json j;
    j["format"] = format;
    j["point_count"] = take.marker_count();
    j["point_rate"] = take.rate_hz;
    j["frame_count"] = take.frame_count();
    j["first_frame"] = take.first_frame;
    j["units"] = take.units;
    j["labels"] = take.layout.names();
    j["names"] = take.layout.names();
    j["analog_count"] = take.analog ? static_cast<int>(take.analog->samples.cols()) : 0;
    j["analog_rate"] = take.analog ? take.analog->rate_hz : 0.0;
    j["event_count"] = take.events.size();
    std::int64_t valid = 0, filled = 0;
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    for (const auto& f : take.frames)
        for (int i = 0; i < f.size(); ++i)
            if (f.valid(i) && f.P.row(i).allFinite()) {
                ++valid;
                filled += f.state[static_cast<std::size_t>(i)] == SampleState::Filled;
                sum += f.P.row(i).transpose();
            }
    j["valid_samples"] = valid;
    j["filled_samples"] = filled;
    j["mean_xyz"] = nullptr;
    if (valid > 0) {
        const Eigen::Vector3d m = sum / static_cast<double>(valid);
        j["mean_xyz"] = {m.x(), m.y(), m.z()};
    }
    j["duration_s"] = take.duration_s();
    nlohmann::json ev = nlohmann::json::array();
    for (const auto& e : take.events)
        ev.push_back({{"label", e.label}, {"context", e.context}, {"description", e.description}, {"time_s", e.time_s}});
    j["events"] = ev;
    j["timecode"] = take.start_timecode ? nlohmann::json(take.start_timecode->to_string()) : nlohmann::json(nullptr);
    j["gaps"] = gaps_json(take);
    j["warnings"] = nlohmann::json::array();
    return j;
}

nlohmann::json inspect_c3d(const std::filesystem::path& path, const InspectOptions& options) {
    C3dReadOptions o;
    o.strict = options.strict;
    o.zeros = options.zeros;
    o.warn = [](const std::string&) {};  // collected in the summary instead
    C3dInfo info;
    const Take take = read_c3d_info(path, o, &info);
    nlohmann::json j = take_summary("c3d", take);
    j["labels"] = info.labels;
    j["units"] = info.has_units ? take.units : std::string();
    j["zero_samples"] = info.zero_samples;
    j["zeros"] = options.zeros == C3dReadOptions::ZeroSamples::Occluded ? "occluded" : "valid";
    j["processor"] = info.processor;
    j["storage"] = info.float_storage ? "float" : "integer";
    j["point_scale"] = info.point_scale;
    j["header_first_frame"] = info.header_first_frame;
    j["header_last_frame"] = info.header_last_frame;
    j["parameter_block"] = info.parameter_block;
    j["data_block"] = info.data_block;
    j["header_event_count"] = info.header_event_count;
    j["parameter_groups"] = info.groups;
    j["warnings"] = utf8_lines(info.warnings);
    return j;
}

nlohmann::json inspect_textgrid(const std::filesystem::path& path) {
    const TextGrid g = read_textgrid(path);
    nlohmann::json j;
    j["format"] = "textgrid";
    j["xmin"] = g.xmin;
    j["xmax"] = g.xmax;
    nlohmann::json tiers = nlohmann::json::array();
    std::size_t intervals = 0;
    for (const auto& t : g.tiers) {
        tiers.push_back({{"name", t.name}, {"intervals", t.intervals.size()}, {"labelled", labelled_segments(t).size()}});
        intervals += t.intervals.size();
    }
    j["tier_count"] = g.tiers.size();
    j["interval_count"] = intervals;
    j["tiers"] = tiers;
    j["warnings"] = utf8_lines(g.warnings);
    return j;
}

nlohmann::json inspect_obj(const std::filesystem::path& path, const InspectOptions& options) {
    ObjReadOptions o;
    o.strict = options.strict;
    std::vector<std::string> warnings;
    o.warn = [&warnings](const std::string& w) { warnings.push_back(w); };
    const Mesh m = read_obj(path, o);
    nlohmann::json j;
    j["format"] = "obj";
    j["vertices"] = m.vertex_count();
    j["faces"] = m.face_count();
    j["normals"] = m.N.rows();
    j["uvs"] = m.UV.rows();
    j["groups"] = m.group_names;
    j["warnings"] = utf8_lines(warnings);
    return j;
}

std::string format(const char* fmt, auto... args) {
    char buf[512];
    std::snprintf(buf, sizeof buf, fmt, args...);
    return buf;
}

std::string str(const nlohmann::json& j) { return j.get<std::string>(); }

/// One line on the gaps: total, how many markers, the longest and the markers with most.
std::string gaps_line(const nlohmann::json& gaps) {
    const auto count = gaps["count"].get<std::int64_t>();
    if (count == 0) return "  gaps       none\n";
    std::vector<const nlohmann::json*> ms;
    for (const auto& m : gaps["markers"])
        if (m["count"].get<std::int64_t>() > 0) ms.push_back(&m);
    const auto* longest = *std::max_element(ms.begin(), ms.end(), [](const nlohmann::json* a, const nlohmann::json* b) {
        return (*a)["longest"].get<std::int64_t>() < (*b)["longest"].get<std::int64_t>();
    });
    std::string s = format("  gaps       %lld in %d of %zu markers; longest %lld frames (%s)", static_cast<long long>(count),
                           gaps["markers_with_gaps"].get<int>(), gaps["markers"].size(),
                           static_cast<long long>((*longest)["longest"].get<std::int64_t>()), str((*longest)["name"]).c_str());
    std::stable_sort(ms.begin(), ms.end(), [](const nlohmann::json* a, const nlohmann::json* b) {
        return (*a)["count"].get<std::int64_t>() > (*b)["count"].get<std::int64_t>();
    });
    s += "; most:";
    for (std::size_t k = 0; k < ms.size() && k < 5; ++k)
        s += format(" %s %lld", str((*ms[k])["name"]).c_str(), static_cast<long long>((*ms[k])["count"].get<std::int64_t>()));
    return s + "\n";
}

std::string take_text(const nlohmann::json& j) {
    std::string s = str(j["file"]) + ": " + str(j["format"]);
    if (j.contains("processor")) s += " (" + str(j["processor"]) + ", " + str(j["storage"]) + " storage)";
    s += "\n";
    const auto frames = j["frame_count"].get<std::int64_t>();
    const std::string units = str(j["units"]).empty() ? "not stored" : str(j["units"]);
    s += format("  points     %d at %g Hz, %lld frames from frame %lld (%.3f s), units %s\n", j["point_count"].get<int>(),
                j["point_rate"].get<double>(), static_cast<long long>(frames),
                static_cast<long long>(j["first_frame"].get<std::int64_t>()), j["duration_s"].get<double>(), units.c_str());
    const double total = static_cast<double>(j["point_count"].get<int>()) * static_cast<double>(frames);
    const auto valid = j["valid_samples"].get<std::int64_t>();
    s += format("  valid      %lld of %.0f samples (%.1f%%)", static_cast<long long>(valid), total,
                total > 0 ? 100.0 * static_cast<double>(valid) / total : 0.0);
    if (j.value("filled_samples", std::int64_t{0}) > 0)
        s += format(", %lld of them filled", static_cast<long long>(j["filled_samples"].get<std::int64_t>()));
    if (j.contains("zero_samples"))
        s += format(", %lld at (0, 0, 0) read as %s", static_cast<long long>(j["zero_samples"].get<std::int64_t>()),
                    str(j["zeros"]).c_str());
    s += "\n";
    if (!j["mean_xyz"].is_null())
        s += format("  mean xyz   %.3f %.3f %.3f\n", j["mean_xyz"][0].get<double>(), j["mean_xyz"][1].get<double>(),
                    j["mean_xyz"][2].get<double>());
    s += j["analog_count"].get<int>() > 0
             ? format("  analog     %d channels at %g Hz\n", j["analog_count"].get<int>(), j["analog_rate"].get<double>())
             : std::string("  analog     none\n");
    s += "  events     " + std::to_string(j["event_count"].get<std::size_t>());
    for (const auto& e : j["events"])
        s += " " + str(e["context"]) + (str(e["context"]).empty() ? "" : ":") + str(e["label"]) +
             format("@%.3fs", e["time_s"].get<double>());
    s += "\n";
    if (!j["timecode"].is_null()) s += "  timecode   " + str(j["timecode"]) + "\n";
    s += "  labels    ";
    for (const auto& l : j["labels"]) s += " " + str(l);
    s += "\n" + gaps_line(j["gaps"]);
    for (const auto& w : j["warnings"]) s += "  warning    " + str(w) + "\n";
    return s;
}

}  // namespace

bool InspectOptions::valid(std::string* why) const {
    if (zeros != C3dReadOptions::ZeroSamples::Occluded && zeros != C3dReadOptions::ZeroSamples::Valid) {
        if (why) *why = "zeros must be occluded or valid";
        return false;
    }
    return true;
}

std::vector<MarkerGaps> marker_gaps(const Take& take) {
    std::vector<MarkerGaps> out(static_cast<std::size_t>(take.marker_count()));
    for (int i = 0; i < take.marker_count(); ++i) {
        MarkerGaps& g = out[static_cast<std::size_t>(i)];
        g.name = take.layout[i].name;
        std::size_t start = 0;
        bool open = false;
        for (std::size_t f = 0; f <= take.frames.size(); ++f) {
            const bool gap = f < take.frames.size() && (i >= take.frames[f].size() || !take.frames[f].valid(i));
            if (gap && !open) start = f, open = true;
            if (!gap && open) {
                g.ranges.emplace_back(take.frames[start].index, take.frames[f - 1].index);
                g.longest = std::max<std::int64_t>(g.longest, static_cast<std::int64_t>(f - start));
                open = false;
            }
        }
    }
    return out;
}

nlohmann::json inspect_file(const std::filesystem::path& path, const InspectOptions& options) {
    std::string why;
    if (!options.valid(&why)) throw UsageError(why);
    std::error_code ec;
    if (!std::filesystem::exists(path, ec)) throw IoError(path, "no such file");
    require_not_folder(path);
    const std::string ext = lower_extension(path);
    nlohmann::json j;
    if (ext == ".c3d")
        j = inspect_c3d(path, options);
    else if (ext == ".trc")
        j = take_summary("trc", read_trc(path));
    else if (ext == ".textgrid")
        j = inspect_textgrid(path);
    else if (ext == ".obj")
        j = inspect_obj(path, options);
    else
        throw FormatError(path, "unknown file type '" + ext + "' (expected .c3d, .trc, .TextGrid or .obj)");
    j["file"] = json_path(path);
    return j;
}

std::string inspect_text(const nlohmann::json& report) {
    if (report.contains("point_count")) return take_text(report);
    std::string s = str(report["file"]) + ": " + str(report["format"]) + "\n";
    for (auto it = report.begin(); it != report.end(); ++it)
        if (it.key() != "format" && it.key() != "file") s += "  " + it.key() + "  " + inspect_json_text(it.value(), -1) + "\n";
    return s;
}

std::string inspect_json_text(const nlohmann::json& report, int indent) {
    return report.dump(indent, ' ', false, nlohmann::json::error_handler_t::replace);
}

}  // namespace mofrag::replay
