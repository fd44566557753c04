#include "replay/layout_json.h"

#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <sstream>

#include "core/error.h"
#include "replay/json_file.h"

namespace mofrag::replay {

namespace {

std::string all_group_names() {
    std::string s;
    for (auto g : {MarkerGroup::Forehead, MarkerGroup::Brow, MarkerGroup::Nose, MarkerGroup::Cheek,
                   MarkerGroup::LipUpper, MarkerGroup::LipLower, MarkerGroup::Chin, MarkerGroup::Jaw,
                   MarkerGroup::Jig, MarkerGroup::Other}) {
        if (!s.empty()) s += ", ";
        s += group_name(g);
    }
    return s;
}

}  // namespace

MarkerLayout read_layout_json(const std::filesystem::path& path) {
    const nlohmann::json j = read_json_file(path);
    if (!j.is_object() || !j.contains("markers") || !j["markers"].is_array())
        throw FormatError(path, "expected an object with a \"markers\" array");
    MarkerLayout layout;
    const auto& markers = j["markers"];
    for (size_t i = 0; i < markers.size(); ++i) {
        const auto& m = markers[i];
        const std::string where = "markers[" + std::to_string(i) + "]";
        if (!m.is_object() || !m.contains("name") || !m["name"].is_string() || m["name"].get<std::string>().empty())
            throw FormatError(path, where + " needs a non-empty string \"name\"");
        MarkerInfo info;
        info.name = m["name"].get<std::string>();
        if (m.contains("group") && !m["group"].is_null()) {
            if (!m["group"].is_string()) throw FormatError(path, where + " (" + info.name + "): \"group\" must be a string");
            const std::string g = m["group"].get<std::string>();
            auto group = group_from_name(g);
            if (!group)
                throw FormatError(path, where + " (" + info.name + "): unknown group \"" + g + "\" (known: " +
                                            all_group_names() + ")");
            info.group = *group;
        }
        if (m.contains("vertex") && !m["vertex"].is_null()) {
            if (!m["vertex"].is_number_integer() || m["vertex"].get<std::int64_t>() < 0 ||
                m["vertex"].get<std::int64_t>() > std::numeric_limits<int>::max())
                throw FormatError(path, where + " (" + info.name + "): \"vertex\" must be a non-negative integer");
            info.vertex = m["vertex"].get<int>();
        }
        if (!layout.add(info)) throw FormatError(path, where + ": duplicate marker name \"" + info.name + "\"");
    }
    if (j.contains("triangles") && !j["triangles"].is_null()) {
        const auto& t = j["triangles"];
        if (!t.is_array()) throw FormatError(path, "\"triangles\" must be an array of [i, j, k]");
        layout.triangles.resize(static_cast<Eigen::Index>(t.size()), 3);
        for (size_t r = 0; r < t.size(); ++r) {
            const std::string where = "triangles[" + std::to_string(r) + "]";
            if (!t[r].is_array() || t[r].size() != 3) throw FormatError(path, where + " must be [i, j, k]");
            for (int c = 0; c < 3; ++c) {
                const auto& v = t[r][static_cast<size_t>(c)];
                if (!v.is_number_integer()) throw FormatError(path, where + " must hold integers");
                const auto idx = v.get<std::int64_t>();
                if (idx < 0 || idx >= layout.size())
                    throw FormatError(path, where + " refers to marker " + std::to_string(idx) + " of " +
                                                std::to_string(layout.size()));
                layout.triangles(static_cast<Eigen::Index>(r), c) = static_cast<int>(idx);
            }
        }
    }
    return layout;
}

void validate_layout(const MarkerLayout& layout, const Mesh& mesh, const std::filesystem::path& path) {
    const int nv = mesh.vertex_count();
    for (int i = 0; i < layout.size(); ++i) {
        const MarkerInfo& m = layout[i];
        if (m.vertex && (*m.vertex < 0 || *m.vertex >= nv))
            throw FormatError(path, "marker " + m.name + " (markers[" + std::to_string(i) + "]) is bound to vertex " +
                                        std::to_string(*m.vertex) + " but the mesh has " + std::to_string(nv) +
                                        " vertices (0.." + std::to_string(nv - 1) + ")");
    }
}

void write_layout_json(const std::filesystem::path& path, const MarkerLayout& layout) {
    nlohmann::json j;
    j["markers"] = nlohmann::json::array();
    for (const auto& m : layout.markers()) {
        nlohmann::json e{{"name", m.name}, {"group", std::string(group_name(m.group))}};
        if (m.vertex) e["vertex"] = *m.vertex;
        j["markers"].push_back(std::move(e));
    }
    if (layout.triangles.rows() > 0) {
        j["triangles"] = nlohmann::json::array();
        for (Eigen::Index r = 0; r < layout.triangles.rows(); ++r) {
            const auto& T = layout.triangles;
            if ((T.row(r).array() < 0).any() || (T.row(r).array() >= layout.size()).any())
                throw Error("write_layout_json " + path.string() + ": triangle " + std::to_string(r) +
                            " refers to a marker out of range");
            j["triangles"].push_back({T(r, 0), T(r, 1), T(r, 2)});
        }
    }
    std::ofstream out(path, std::ios::binary);
    if (!out) throw IoError(path, "cannot open for writing");
    out << j.dump(2) << '\n';
    if (!out) throw IoError(path, "write failed");
}

}  // namespace mofrag::replay
