#include "bind/binding_file.h"

#include <fstream>
#include <nlohmann/json.hpp>

#include "core/error.h"
#include "deform/face_parts.h"
#include "replay/obj.h"

namespace mofrag::bind {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

json vec(const Eigen::Vector3d& v) { return json::array({v.x(), v.y(), v.z()}); }

Eigen::Vector3d read_vec(const json& j, const fs::path& path, const std::string& what) {
    if (!j.is_array() || j.size() != 3) throw FormatError(path, what + ": expected [x, y, z]");
    Eigen::Vector3d v;
    for (int k = 0; k < 3; ++k) {
        if (!j[static_cast<size_t>(k)].is_number()) throw FormatError(path, what + ": expected a number");
        v(k) = j[static_cast<size_t>(k)].get<double>();
    }
    if (!v.allFinite()) throw FormatError(path, what + ": not finite");
    return v;
}

const json& field(const json& j, const char* name, const fs::path& path, const std::string& where) {
    if (!j.is_object() || !j.contains(name)) throw FormatError(path, where + ": missing \"" + name + "\"");
    return j.at(name);
}

double number(const json& j, const char* name, const fs::path& path, const std::string& where) {
    const json& v = field(j, name, path, where);
    if (!v.is_number()) throw FormatError(path, where + ": \"" + name + "\" must be a number");
    const double x = v.get<double>();
    if (!std::isfinite(x)) throw FormatError(path, where + ": \"" + name + "\" is not finite");
    return x;
}

std::string text(const json& j, const char* name, const fs::path& path, const std::string& where) {
    const json& v = field(j, name, path, where);
    if (!v.is_string()) throw FormatError(path, where + ": \"" + name + "\" must be a string");
    return v.get<std::string>();
}

}  // namespace

void write_binding(const fs::path& path, const Binding& b) {
    json j;
    j["format"] = "mofrag-binding";
    j["version"] = b.version;
    fs::path dir = path.parent_path();
    if (dir.empty()) dir = ".";
    std::error_code ec;
    const fs::path abs_mesh = fs::absolute(b.mesh, ec);
    const fs::path abs_dir = fs::absolute(dir, ec);
    fs::path rel = abs_mesh.lexically_relative(abs_dir);
    j["mesh"] = (rel.empty() ? abs_mesh : rel).generic_string();
    j["mesh_units_mm"] = b.mesh_units_mm;
    j["up_axis"] = std::string(1, b.up_axis);
    j["take"] = b.take;
    j["neutral_frame"] = b.neutral_frame;
    json r = json::array();
    for (int i = 0; i < 3; ++i) r.push_back(vec(b.take_to_mesh.R.row(i).transpose()));
    j["take_to_mesh"] = {{"scale", b.take_to_mesh.scale}, {"rotation", r}, {"translation", vec(b.take_to_mesh.t)}};
    j["flag_threshold_mm"] = b.flag_threshold_mm;
    json markers = json::array();
    for (const BoundMarker& m : b.markers)
        markers.push_back({{"name", m.name},
                           {"group", std::string(group_name(m.group))},
                           {"vertex", m.vertex},
                           {"distance_mm", m.distance_mm},
                           {"head", vec(m.head)},
                           {"surface", vec(m.surface)}});
    j["markers"] = markers;
    json jig = json::array();
    for (const JigMarker& m : b.jig) jig.push_back({{"name", m.name}, {"rest", vec(m.rest)}});
    j["jig"] = jig;
    std::ofstream out(path);
    if (!out) throw IoError(path, "cannot open for writing");
    out << j.dump(1, ' ', false, json::error_handler_t::replace) << '\n';
    if (!out) throw IoError(path, "write failed");
}

Binding read_binding(const fs::path& path) {
    std::ifstream in(path);
    if (!in) throw IoError(path, "cannot open (a binding JSON written by `mofrag bind`)");
    json j;
    try {
        j = json::parse(in);
    } catch (const json::exception& e) {
        throw FormatError(path, std::string("not JSON: ") + e.what());
    }
    if (!j.is_object() || j.value("format", std::string()) != "mofrag-binding")
        throw FormatError(path, "not a binding file (expected \"format\": \"mofrag-binding\")");
    Binding b;
    b.version = static_cast<int>(number(j, "version", path, "binding"));
    if (b.version != kBindingVersion)
        throw FormatError(path, "binding version " + std::to_string(b.version) + ", this build reads version " +
                                    std::to_string(kBindingVersion));
    fs::path dir = path.parent_path();
    b.mesh = dir / fs::path(text(j, "mesh", path, "binding"));
    b.mesh_units_mm = number(j, "mesh_units_mm", path, "binding");
    if (!(b.mesh_units_mm > 0)) throw FormatError(path, "mesh_units_mm must be > 0");
    const std::string up = text(j, "up_axis", path, "binding");
    if (up != "x" && up != "y" && up != "z") throw FormatError(path, "up_axis must be x, y or z, not '" + up + "'");
    b.up_axis = up[0];
    if (j.contains("take") && j["take"].is_string()) b.take = j["take"].get<std::string>();
    b.neutral_frame = static_cast<std::int64_t>(number(j, "neutral_frame", path, "binding"));
    const json& tm = field(j, "take_to_mesh", path, "binding");
    b.take_to_mesh.scale = number(tm, "scale", path, "take_to_mesh");
    const json& r = field(tm, "rotation", path, "take_to_mesh");
    if (!r.is_array() || r.size() != 3) throw FormatError(path, "take_to_mesh.rotation: expected 3 rows");
    for (int i = 0; i < 3; ++i)
        b.take_to_mesh.R.row(i) = read_vec(r[static_cast<size_t>(i)], path, "take_to_mesh.rotation").transpose();
    b.take_to_mesh.t = read_vec(field(tm, "translation", path, "take_to_mesh"), path, "take_to_mesh.translation");
    if (j.contains("flag_threshold_mm") && j["flag_threshold_mm"].is_number())
        b.flag_threshold_mm = j["flag_threshold_mm"].get<double>();
    const json& ms = field(j, "markers", path, "binding");
    if (!ms.is_array()) throw FormatError(path, "markers: expected an array");
    for (size_t k = 0; k < ms.size(); ++k) {
        const std::string where = "markers[" + std::to_string(k) + "]";
        BoundMarker m;
        m.name = text(ms[k], "name", path, where);
        const auto g = group_from_name(text(ms[k], "group", path, where));
        if (!g) throw FormatError(path, where + " (" + m.name + "): unknown group");
        m.group = *g;
        const double v = number(ms[k], "vertex", path, where);
        if (v < 0 || v != std::floor(v)) throw FormatError(path, where + " (" + m.name + "): vertex must be an index >= 0");
        m.vertex = static_cast<int>(v);
        m.distance_mm = number(ms[k], "distance_mm", path, where);
        m.head = read_vec(field(ms[k], "head", path, where), path, where + ".head");
        m.surface = read_vec(field(ms[k], "surface", path, where), path, where + ".surface");
        b.markers.push_back(std::move(m));
    }
    const json& jg = field(j, "jig", path, "binding");
    if (!jg.is_array()) throw FormatError(path, "jig: expected an array");
    for (size_t k = 0; k < jg.size(); ++k) {
        const std::string where = "jig[" + std::to_string(k) + "]";
        JigMarker m;
        m.name = text(jg[k], "name", path, where);
        m.rest = read_vec(field(jg[k], "rest", path, where), path, where + ".rest");
        b.jig.push_back(std::move(m));
    }
    if (b.markers.size() < 4) throw FormatError(path, "a binding needs at least 4 skin markers, this one has " +
                                                          std::to_string(b.markers.size()));
    return b;
}

MarkerLayout binding_layout(const Binding& b) {
    std::vector<MarkerInfo> info;
    for (const BoundMarker& m : b.markers) info.push_back({m.name, m.group, m.vertex});
    for (const JigMarker& m : b.jig) info.push_back({m.name, MarkerGroup::Jig, std::nullopt});
    return MarkerLayout(info);
}

deform::FaceBinding face_binding(const Binding& b, const std::string& source) {
    std::error_code ec;
    if (!fs::exists(b.mesh, ec))
        throw IoError(b.mesh, "the mesh of binding " + source + " is missing (paths are relative to the binding file)");
    Mesh mesh = replay::read_obj(b.mesh);
    if (const std::string why = mesh_problem(mesh); !why.empty()) throw FormatError(b.mesh, why);
    mesh.V *= b.mesh_units_mm;
    for (const BoundMarker& m : b.markers)
        if (m.vertex >= mesh.vertex_count())
            throw FormatError(source, "marker " + m.name + " is bound to vertex " + std::to_string(m.vertex) + ", but " +
                                          b.mesh.string() + " has " + std::to_string(mesh.vertex_count()) +
                                          " vertices (a different mesh?)");
    Positions jig_rest(static_cast<Eigen::Index>(b.jig.size()), 3);
    for (size_t k = 0; k < b.jig.size(); ++k) jig_rest.row(static_cast<Eigen::Index>(k)) = b.jig[k].rest.transpose();
    auto shared = std::make_shared<const Mesh>(std::move(mesh));
    deform::FaceBinding f =
        deform::bind_layout(shared, binding_layout(b), jig_rest, b.mesh.filename().string(), source);
    Positions src(static_cast<Eigen::Index>(b.markers.size()), 3), dst(src.rows(), 3);
    for (size_t k = 0; k < b.markers.size(); ++k) {
        src.row(static_cast<Eigen::Index>(k)) = b.markers[k].head.transpose();
        dst.row(static_cast<Eigen::Index>(k)) = f.rest.row(static_cast<Eigen::Index>(k));
    }
    try {
        f.warp = std::make_shared<const deform::RetargetWarp>(src, dst);
    } catch (const Error& e) {
        throw FormatError(source, e.what());
    }
    f.rigid_parts = deform::find_rigid_parts(*f.mesh, f.rest);
    return f;
}

void check_take_markers(const Binding& b, const MarkerLayout& take_layout, const std::string& take_path,
                        const std::string& binding_path) {
    std::vector<std::string> missing;
    for (const BoundMarker& m : b.markers)
        if (!take_layout.index_of(m.name)) missing.push_back(m.name);
    for (const JigMarker& m : b.jig)
        if (!take_layout.index_of(m.name)) missing.push_back(m.name);
    if (missing.empty()) return;
    std::string list;
    for (size_t i = 0; i < missing.size() && i < 8; ++i) list += (i ? ", " : "") + missing[i];
    if (missing.size() > 8) list += ", …";
    throw FormatError(take_path, "take has no marker named " + list + " (" + std::to_string(missing.size()) + " of the " +
                                     std::to_string(b.markers.size() + b.jig.size()) + " markers of binding " +
                                     binding_path + ")");
}

}  // namespace mofrag::bind
