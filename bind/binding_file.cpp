#include "bind/binding_file.h"

#include <cmath>
#include <cstdio>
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

std::string num(double x) {
    char b[32];
    std::snprintf(b, sizeof b, "%g", x);
    return b;
}

// Bounds on what a binding may hold. A face is a few hundred mm across and a capture volume a
// few metres: a coordinate or distance of a kilometre is a damaged file, and far beyond it the
// warp's arithmetic overflows (1e300 mm comes out as NaN).
constexpr double kMaxCoordinateMm = 1e6;
constexpr double kMaxScale = 1e6;  // take mm → mesh mm; also the inverse bound (1e-6)
// Largest |RᵀR − I| entry of a rotation as written (17 significant digits).
constexpr double kRotationTolerance = 1e-6;

Eigen::Vector3d read_vec(const json& j, const fs::path& path, const std::string& what,
                         double limit = kMaxCoordinateMm) {
    if (!j.is_array() || j.size() != 3) throw FormatError(path, what + ": expected [x, y, z]");
    Eigen::Vector3d v;
    for (int k = 0; k < 3; ++k) {
        const json& e = j[static_cast<size_t>(k)];
        if (!e.is_number()) throw FormatError(path, what + ": expected a number");
        v(k) = e.get<double>();
        if (!std::isfinite(v(k)) || std::abs(v(k)) > limit)
            throw FormatError(path, what + ": each coordinate must be a finite number in [-" + num(limit) + ", " +
                                        num(limit) + "], got " + e.dump());
    }
    return v;
}

const json& field(const json& j, const char* name, const fs::path& path, const std::string& where) {
    if (!j.is_object() || !j.contains(name)) throw FormatError(path, where + ": missing \"" + name + "\"");
    return j.at(name);
}

// A number in [lo, hi] (a whole one when `whole`); `open_lo` leaves lo itself out.
double bounded(const json& j, const char* name, const fs::path& path, const std::string& where, double lo, double hi,
               bool open_lo = false, bool whole = false) {
    const json& v = field(j, name, path, where);
    const double x = v.is_number() ? v.get<double>() : NAN;
    const bool ok = std::isfinite(x) && (open_lo ? x > lo : x >= lo) && x <= hi && (!whole || x == std::floor(x));
    if (ok) return x;
    const std::string want = whole ? "a whole number" : lo > 0 || (lo == 0 && open_lo) ? "a finite positive number"
                                                                                         : "a finite number";
    throw FormatError(path, where + ": \"" + name + "\" must be " + want + " in " + (open_lo ? "(" : "[") + num(lo) +
                                ", " + num(hi) + "], got " + v.dump());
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
    b.version = static_cast<int>(bounded(j, "version", path, "binding", 0, 1e6, false, true));
    if (b.version != kBindingVersion)
        throw FormatError(path, "binding version " + std::to_string(b.version) + ", this build reads version " +
                                    std::to_string(kBindingVersion));
    fs::path dir = path.parent_path();
    b.mesh = dir / fs::path(text(j, "mesh", path, "binding"));
    b.mesh_units_mm = bounded(j, "mesh_units_mm", path, "binding", 0, kMaxScale, true);
    const std::string up = text(j, "up_axis", path, "binding");
    if (up != "x" && up != "y" && up != "z") throw FormatError(path, "up_axis must be x, y or z, not '" + up + "'");
    b.up_axis = up[0];
    if (j.contains("take") && j["take"].is_string()) b.take = j["take"].get<std::string>();
    b.neutral_frame = static_cast<std::int64_t>(bounded(j, "neutral_frame", path, "binding", 0, 1e12, false, true));
    const json& tm = field(j, "take_to_mesh", path, "binding");
    b.take_to_mesh.scale = bounded(tm, "scale", path, "take_to_mesh", 1 / kMaxScale, kMaxScale);
    const json& r = field(tm, "rotation", path, "take_to_mesh");
    if (!r.is_array() || r.size() != 3) throw FormatError(path, "take_to_mesh.rotation: expected 3 rows");
    for (int i = 0; i < 3; ++i)
        b.take_to_mesh.R.row(i) = read_vec(r[static_cast<size_t>(i)], path, "take_to_mesh.rotation", 2).transpose();
    // A proper rotation: orthonormal rows, determinant +1 (not a zero, scaled or mirrored matrix).
    const Eigen::Matrix3d& R = b.take_to_mesh.R;
    const double off = (R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
    if (!(off <= kRotationTolerance) || !(R.determinant() > 0)) {
        char detail[256];
        std::snprintf(detail, sizeof detail,
                      "take_to_mesh: \"rotation\" must be a rotation matrix (orthonormal, determinant +1), got one "
                      "with determinant %.6g and |R^T R - I| up to %.3g",
                      R.determinant(), off);
        throw FormatError(path, detail);
    }
    b.take_to_mesh.t = read_vec(field(tm, "translation", path, "take_to_mesh"), path, "take_to_mesh.translation");
    if (j.contains("flag_threshold_mm") && !j["flag_threshold_mm"].is_null())
        b.flag_threshold_mm = bounded(j, "flag_threshold_mm", path, "binding", 0, kMaxCoordinateMm);
    const json& ms = field(j, "markers", path, "binding");
    if (!ms.is_array()) throw FormatError(path, "markers: expected an array");
    for (size_t k = 0; k < ms.size(); ++k) {
        const std::string where = "markers[" + std::to_string(k) + "]";
        BoundMarker m;
        m.name = text(ms[k], "name", path, where);
        const auto g = group_from_name(text(ms[k], "group", path, where));
        if (!g) throw FormatError(path, where + " (" + m.name + "): unknown group");
        m.group = *g;
        const std::string named = where + " (" + m.name + ")";
        m.vertex = static_cast<int>(bounded(ms[k], "vertex", path, named, 0, 2147483647.0, false, true));
        m.distance_mm = bounded(ms[k], "distance_mm", path, named, 0, kMaxCoordinateMm);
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
    // A head band gives the head's pose only from three markers that are not on one line.
    if (b.jig.size() == 1 || b.jig.size() == 2)
        throw FormatError(path, "jig: a head band needs at least 3 markers for a head pose, this one has " +
                                    std::to_string(b.jig.size()));
    if (b.jig.size() >= 3) {
        double widest = 0;  // twice the largest triangle area over the band's rest positions, mm²
        for (size_t a = 0; a < b.jig.size(); ++a)
            for (size_t c = a + 1; c < b.jig.size(); ++c)
                for (size_t d = c + 1; d < b.jig.size(); ++d)
                    widest = std::max(widest, (b.jig[c].rest - b.jig[a].rest).cross(b.jig[d].rest - b.jig[a].rest).norm());
        if (!(widest > 1.0))
            throw FormatError(path, "jig: the head band's rest positions lie on one line (or one point), so they give "
                                    "no head pose");
    }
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
