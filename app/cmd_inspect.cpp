#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>

#include "app/commands.h"
#include "core/error.h"
#include "replay/c3d.h"
#include "replay/obj.h"
#include "replay/textgrid.h"
#include "replay/trc.h"

namespace mofrag::app {

namespace {

struct InspectArgs {
    std::string file;
    bool json = false;
    bool strict = false;
};

std::string extension_of(const std::string& file) {
    std::string ext = std::filesystem::path(file).extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    return ext;
}

/// The keys every marker-file summary has (C3D and TRC), with the meanings of `mofrag inspect`.
nlohmann::json take_summary(const std::string& format, const Take& take) {
    nlohmann::json j;
    j["format"] = format;
    j["point_count"] = take.marker_count();
    j["point_rate"] = take.rate_hz;
    j["frame_count"] = take.frame_count();
    j["first_frame"] = take.first_frame;
    j["units"] = take.units;
    j["labels"] = take.layout.names();
    j["analog_count"] = take.analog ? static_cast<int>(take.analog->samples.cols()) : 0;
    j["analog_rate"] = take.analog ? take.analog->rate_hz : 0.0;
    j["event_count"] = take.events.size();
    std::int64_t valid = 0;
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    for (const auto& f : take.frames)
        for (int i = 0; i < f.size(); ++i)
            if (f.valid(i) && f.P.row(i).allFinite()) {
                ++valid;
                sum += f.P.row(i).transpose();
            }
    j["valid_samples"] = valid;
    if (valid > 0) {
        const Eigen::Vector3d m = sum / static_cast<double>(valid);
        j["mean_xyz"] = {m.x(), m.y(), m.z()};
    } else {
        j["mean_xyz"] = nullptr;
    }
    j["duration_s"] = take.duration_s();
    nlohmann::json ev = nlohmann::json::array();
    for (const auto& e : take.events)
        ev.push_back({{"label", e.label}, {"context", e.context}, {"description", e.description}, {"time_s", e.time_s}});
    j["events"] = ev;
    if (take.start_timecode) j["timecode"] = take.start_timecode->to_string();
    else j["timecode"] = nullptr;
    return j;
}

void print_take(const nlohmann::json& j, std::ostream& out) {
    out << j["file"].get<std::string>() << ": " << j["format"].get<std::string>();
    if (j.contains("processor")) out << " (" << j["processor"].get<std::string>() << ", " << j["storage"].get<std::string>() << " storage)";
    out << "\n";
    char buf[256];
    std::snprintf(buf, sizeof buf, "  points     %d at %g Hz, %lld frames from frame %lld (%.3f s), units %s\n",
                  j["point_count"].get<int>(), j["point_rate"].get<double>(), static_cast<long long>(j["frame_count"].get<std::int64_t>()),
                  static_cast<long long>(j["first_frame"].get<std::int64_t>()), j["duration_s"].get<double>(),
                  j["units"].get<std::string>().c_str());
    out << buf;
    const double total = static_cast<double>(j["point_count"].get<int>()) * static_cast<double>(j["frame_count"].get<std::int64_t>());
    std::snprintf(buf, sizeof buf, "  valid      %lld of %.0f samples (%.1f%%)\n", static_cast<long long>(j["valid_samples"].get<std::int64_t>()),
                  total, total > 0 ? 100.0 * static_cast<double>(j["valid_samples"].get<std::int64_t>()) / total : 0.0);
    out << buf;
    if (!j["mean_xyz"].is_null()) {
        std::snprintf(buf, sizeof buf, "  mean xyz   %.3f %.3f %.3f\n", j["mean_xyz"][0].get<double>(), j["mean_xyz"][1].get<double>(),
                      j["mean_xyz"][2].get<double>());
        out << buf;
    }
    if (j["analog_count"].get<int>() > 0) {
        std::snprintf(buf, sizeof buf, "  analog     %d channels at %g Hz\n", j["analog_count"].get<int>(), j["analog_rate"].get<double>());
        out << buf;
    } else {
        out << "  analog     none\n";
    }
    out << "  events     " << j["event_count"].get<std::size_t>();
    for (const auto& e : j["events"]) {
        std::snprintf(buf, sizeof buf, " %s%s%s@%.3fs", e["context"].get<std::string>().c_str(),
                      e["context"].get<std::string>().empty() ? "" : ":", e["label"].get<std::string>().c_str(), e["time_s"].get<double>());
        out << buf;
    }
    out << "\n";
    if (!j["timecode"].is_null()) out << "  timecode   " << j["timecode"].get<std::string>() << "\n";
    out << "  labels    ";
    for (const auto& l : j["labels"]) out << " " << l.get<std::string>();
    out << "\n";
    if (j.contains("warnings"))
        for (const auto& w : j["warnings"]) out << "  warning    " << w.get<std::string>() << "\n";
}

/// Summary of a TRC, TextGrid or OBJ file; std::nullopt for an extension it does not know.
std::optional<nlohmann::json> inspect_other_format(const std::filesystem::path& path, const std::string& ext) {
    if (ext == ".trc") return take_summary("trc", replay::read_trc(path));
    if (ext == ".textgrid") {
        const replay::TextGrid g = replay::read_textgrid(path);
        nlohmann::json j;
        j["format"] = "textgrid";
        j["xmin"] = g.xmin;
        j["xmax"] = g.xmax;
        nlohmann::json tiers = nlohmann::json::array();
        std::size_t intervals = 0;
        for (const auto& t : g.tiers) {
            tiers.push_back({{"name", t.name}, {"intervals", t.intervals.size()},
                             {"labelled", replay::labelled_segments(t).size()}});
            intervals += t.intervals.size();
        }
        j["tier_count"] = g.tiers.size();
        j["interval_count"] = intervals;
        j["tiers"] = tiers;
        j["warnings"] = g.warnings;
        return j;
    }
    if (ext == ".obj") {
        replay::ObjReadOptions o;
        const Mesh m = replay::read_obj(path, o);
        nlohmann::json j;
        j["format"] = "obj";
        j["vertices"] = m.vertex_count();
        j["faces"] = m.face_count();
        j["normals"] = m.N.rows();
        j["uvs"] = m.UV.rows();
        j["groups"] = m.group_names;
        return j;
    }
    return std::nullopt;
}

int run_inspect(const InspectArgs& a) {
    const std::filesystem::path path(a.file);
    std::error_code ec;
    if (!std::filesystem::exists(path, ec)) throw IoError(path, "no such file");
    const std::string ext = extension_of(a.file);
    nlohmann::json j;
    if (ext == ".c3d") {
        replay::C3dReadOptions o;
        o.strict = a.strict;
        o.warn = [](const std::string&) {};  // collected in the summary instead
        replay::C3dInfo info;
        const Take take = replay::read_c3d_info(path, o, &info);
        j = take_summary("c3d", take);
        j["processor"] = info.processor;
        j["storage"] = info.float_storage ? "float" : "integer";
        j["point_scale"] = info.point_scale;
        j["header_first_frame"] = info.header_first_frame;
        j["header_last_frame"] = info.header_last_frame;
        j["parameter_block"] = info.parameter_block;
        j["data_block"] = info.data_block;
        j["header_event_count"] = info.header_event_count;
        j["parameter_groups"] = info.groups;
        j["warnings"] = info.warnings;
    } else if (auto other = inspect_other_format(path, ext)) {
        j = *other;
    } else {
        throw FormatError(path, "unknown file type '" + ext + "' (expected .c3d, .trc, .TextGrid or .obj)");
    }
    j["file"] = a.file;
    if (a.json) {
        std::cout << j.dump(2) << "\n";
    } else if (j.contains("point_count")) {
        print_take(j, std::cout);
    } else {
        std::cout << a.file << ": " << j["format"].get<std::string>() << "\n";
        for (auto it = j.begin(); it != j.end(); ++it)
            if (it.key() != "format" && it.key() != "file") std::cout << "  " << it.key() << "  " << it.value().dump() << "\n";
    }
    return 0;
}

}  // namespace

void add_inspect_command(CLI::App& app, Run& run) {
    auto args = std::make_shared<InspectArgs>();
    auto* sub = app.add_subcommand("inspect", "Summarise a C3D, TRC, TextGrid or OBJ file");
    sub->add_option("file", args->file, "file to summarise (.c3d, .trc, .TextGrid, .obj)")->required();
    sub->add_flag("--json", args->json, "print the summary as one JSON object");
    sub->add_flag("--strict", args->strict, "reject badly formatted C3D files instead of reading what is readable");
    sub->callback([&run, args] { run = [args]() -> int { return run_inspect(*args); }; });
}

}  // namespace mofrag::app
