#include "replay/obj.h"

// Linked against tinyobjloader_double (positions parsed as double, not float).
#include <tiny_obj_loader.h>
static_assert(sizeof(tinyobj::real_t) == sizeof(double), "build against tinyobjloader::tinyobjloader_double");

#include <algorithm>
#include <array>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <optional>
#include <sstream>

#include "core/error.h"
#include "replay/json_file.h"

namespace mofrag::replay {

namespace {

// Per-vertex attribute from per-corner indices: well defined only if every corner of a vertex
// names the same attribute value. Returns false (and leaves `out` untouched) otherwise.
template <int Dim, typename Matrix>
bool per_vertex(const std::vector<tinyobj::real_t>& values, const std::vector<std::pair<int, int>>& corners,
                int vertices, Matrix& out) {
    if (values.empty() || corners.empty()) return false;
    const int count = static_cast<int>(values.size() / Dim);
    std::vector<int> index(static_cast<size_t>(vertices), -1);
    for (const auto& [v, a] : corners) {
        if (a < 0 || a >= count) return false;  // a corner without this attribute
        int& slot = index[static_cast<size_t>(v)];
        if (slot == a || slot < 0) {
            slot = a;
            continue;
        }
        for (int d = 0; d < Dim; ++d)  // different index, maybe the same value
            if (values[static_cast<size_t>(slot * Dim + d)] != values[static_cast<size_t>(a * Dim + d)]) return false;
    }
    Matrix M = Matrix::Zero(vertices, Dim);
    for (int v = 0; v < vertices; ++v) {
        const int a = index[static_cast<size_t>(v)];
        if (a < 0) continue;  // vertex used by no face
        for (int d = 0; d < Dim; ++d) M(v, d) = values[static_cast<size_t>(a * Dim + d)];
    }
    out = std::move(M);
    return true;
}

bool finite_number(const std::string& token) {
    const char* b = token.data();
    const char* e = b + token.size();
    if (b != e && *b == '+') ++b;
    double v = 0;
    const auto r = std::from_chars(b, e, v);
    return r.ec == std::errc() && r.ptr == e && std::isfinite(v);
}

/// What is wrong with one `v` or `f` line, or an empty string. tinyobjloader reads an
/// unreadable or missing coordinate as 0 and drops a face with fewer than 3 corners, both
/// without a word, so the lines are checked here first.
std::string line_problem(const std::string& line) {
    std::istringstream in(line);
    std::string key, token;
    in >> key;
    if (key != "v" && key != "f") return {};
    std::vector<std::string> tokens;
    while (in >> token) tokens.push_back(token);
    if (key == "f") {
        if (tokens.size() < 3) return "face has " + std::to_string(tokens.size()) + " corners, needs at least 3";
        return {};
    }
    if (tokens.size() < 3) return "vertex has " + std::to_string(tokens.size()) + " coordinates, expected 3";
    for (std::size_t k = 0; k < 3; ++k)
        if (!finite_number(tokens[k])) return "vertex coordinate \"" + tokens[k] + "\" is not a finite number";
    return {};
}

/// The material named by a `usemtl` line, or std::nullopt for any other line.
std::optional<std::string> usemtl_name(const std::string& line) {
    std::istringstream in(line);
    std::string key, name;
    in >> key;
    if (key != "usemtl") return std::nullopt;
    in >> name;
    return name;
}

/// The files named by a `mtllib` line (appended to `out`); nothing for any other line.
void mtllib_names(const std::string& line, std::vector<std::string>& out) {
    std::istringstream in(line);
    std::string key, name;
    in >> key;
    if (key != "mtllib") return;
    while (in >> name) out.push_back(name);
}

/// What check_lines finds besides problems.
struct ObjLines {
    std::vector<std::string> face_material;  // per kept `f` line
    std::vector<std::string> mtllibs;        // the `mtllib` files, as written
};

/// Checks every `v` and `f` line of `text`: strict throws on the first problem, lenient warns.
/// Returns, per `f` line that tinyobjloader keeps (≥ 3 corners), the material of the last
/// `usemtl` before it ("" before the first): tinyobjloader drops names it finds in no .mtl;
/// and the `mtllib` files named.
ObjLines check_lines(const std::string& text, const std::filesystem::path& path, const ObjReadOptions& options) {
    ObjLines found;
    std::vector<std::string>& face_material = found.face_material;
    std::string material;
    std::size_t start = 0;
    for (long number = 1; start < text.size(); ++number) {
        std::size_t end = text.find('\n', start);
        if (end == std::string::npos) end = text.size();
        const std::string line = text.substr(start, end - start);
        const std::string what = line_problem(line);
        start = end + 1;
        if (auto m = usemtl_name(line)) material = *m;
        mtllib_names(line, found.mtllibs);
        if (what.empty() && line.size() > 1 && line[0] == 'f' && std::isspace(static_cast<unsigned char>(line[1])))
            face_material.push_back(material);
        if (what.empty()) continue;
        const std::string where = "line " + std::to_string(number) + ": " + what;
        if (options.strict) throw FormatError(path, where);
        const std::string where_line = path.string() + ": " + where;
        if (options.warn)
            options.warn(where_line);
        else
            std::fprintf(stderr, "mofrag: warning: %s\n", where_line.c_str());
    }
    return found;
}

/// Diffuse colours (RGB 0..1) by material name from the .mtl files `names` (relative to the
/// OBJ's folder): a material's `Kd` when it has one and no diffuse texture (`map_Kd`, of which
/// Kd is only a tint). A .mtl that is missing or unreadable gives no colours, as it gave no
/// geometry: the mesh reads the same without it.
std::map<std::string, std::array<float, 3>> mtl_diffuse(const std::filesystem::path& obj,
                                                        const std::vector<std::string>& names) {
    std::map<std::string, std::array<float, 3>> out;
    for (const std::string& name : names) {
        std::ifstream file(obj.parent_path() / name, std::ios::binary);
        if (!file) continue;
        std::ostringstream ss;
        ss << file.rdbuf();
        if (file.bad()) continue;
        const std::string text = ss.str();
        // tinyobjloader leaves an absent Kd at 0 (black, a real colour), so which materials
        // give one is read from the text.
        std::map<std::string, bool> has_kd;
        std::istringstream lines(text);
        std::string line, current;
        while (std::getline(lines, line)) {
            std::istringstream in(line);
            std::string key;
            in >> key;
            if (key == "newmtl") {
                current.clear();
                in >> current;
            } else if (key == "Kd" && !current.empty()) {
                has_kd[current] = true;
            }
        }
        std::istringstream in(text);
        std::map<std::string, int> index;
        std::vector<tinyobj::material_t> materials;
        std::string warn, err;
        tinyobj::LoadMtl(&index, &materials, &in, &warn, &err);
        for (const tinyobj::material_t& m : materials) {
            if (!has_kd[m.name] || !m.diffuse_texname.empty() || out.count(m.name)) continue;
            std::array<float, 3> rgb{};
            bool ok = true;
            for (int k = 0; k < 3; ++k) {
                const double c = m.diffuse[k];
                ok = ok && std::isfinite(c);
                rgb[static_cast<size_t>(k)] = static_cast<float>(std::clamp(c, 0.0, 1.0));
            }
            if (ok) out[m.name] = rgb;
        }
    }
    return out;
}

void put(std::string& s, double x) {
    char buf[32];
    auto r = std::to_chars(buf, buf + sizeof buf, x);
    s.append(buf, r.ptr);
}

/// The file's text, checked line by line and parsed by tinyobjloader (no triangulation);
/// returns what check_lines found.
ObjLines load_obj(const std::filesystem::path& path, const ObjReadOptions& options,
                                  tinyobj::attrib_t& attrib, std::vector<tinyobj::shape_t>& shapes) {
    require_not_folder(path);
    std::ifstream file(path, std::ios::binary);
    if (!file) throw IoError(path, "cannot open for reading");
    std::ostringstream ss;
    ss << file.rdbuf();
    if (file.bad()) throw IoError(path, "read failed");
    const std::string text = ss.str();
    ObjLines found = check_lines(text, path, options);
    std::istringstream in(text);
    std::vector<tinyobj::material_t> materials;
    std::string warn, err;
    // The geometry needs no materials (mtl_diffuse reads their colours); a reader that finds
    // none keeps a missing .mtl from mattering.
    struct NoMaterials : tinyobj::MaterialReader {
        bool operator()(const std::string&, std::vector<tinyobj::material_t>*, std::map<std::string, int>*,
                        std::string*, std::string*) override {
            return true;
        }
    } no_materials;
    // Triangulation is done here (fan, in file corner order) so the result does not depend on
    // tinyobjloader's choice of diagonal.
    const bool ok = tinyobj::LoadObj(&attrib, &shapes, &materials, &warn, &err, &in, &no_materials,
                                     /*triangulate=*/false, /*default_vcols_fallback=*/false);
    if (!ok) {
        while (!err.empty() && (err.back() == '\n' || err.back() == '\r')) err.pop_back();
        throw FormatError(path, err.empty() ? "not a readable OBJ" : err);
    }
    return found;
}

}  // namespace

Mesh read_obj(const std::filesystem::path& path, const ObjReadOptions& options) {
    tinyobj::attrib_t attrib;
    std::vector<tinyobj::shape_t> shapes;
    const ObjLines found = load_obj(path, options, attrib, shapes);
    const std::vector<std::string>& face_material = found.face_material;
    const int nv = static_cast<int>(attrib.vertices.size() / 3);
    if (nv == 0) throw FormatError(path, "no vertices (`v` lines) found");

    Mesh mesh;
    mesh.V.resize(nv, 3);
    for (int i = 0; i < nv; ++i)
        for (int d = 0; d < 3; ++d) {
            const double x = attrib.vertices[static_cast<size_t>(3 * i + d)];
            if (!std::isfinite(x)) throw FormatError(path, "vertex " + std::to_string(i + 1) + " is not finite");
            mesh.V(i, d) = x;
        }

    std::vector<Eigen::Vector3i> faces;
    std::vector<int> face_group;
    std::vector<std::pair<int, int>> uv_corners, n_corners;
    // Face groups only when the file names some (`g`/`o`, `usemtl`); same-named blocks share one
    // group. A face's group is its `g`/`o` name, its material, or "group/material" with both.
    size_t polygons = 0;
    for (const auto& s : shapes) polygons += s.mesh.num_face_vertices.size();
    const bool materials = polygons == face_material.size() &&
                           std::any_of(face_material.begin(), face_material.end(), [](auto& m) { return !m.empty(); });
    bool named_groups = materials;
    for (const auto& s : shapes) named_groups = named_groups || !s.name.empty();
    std::vector<std::string> group_material;  // per group: its material, or ""
    auto group_of = [&](const std::string& shape, size_t polygon) {
        std::string name = shape;
        const std::string material = materials ? face_material[polygon] : std::string();
        if (!material.empty()) name += (name.empty() ? "" : "/") + material;
        if (name.empty()) name = "default";
        const auto it = std::find(mesh.group_names.begin(), mesh.group_names.end(), name);
        const int index = static_cast<int>(it - mesh.group_names.begin());
        if (it == mesh.group_names.end()) {
            mesh.group_names.push_back(name);
            group_material.push_back(material);
        }
        return index;
    };
    size_t polygon = 0;
    long face_number = 0;
    for (size_t si = 0; si < shapes.size(); ++si) {
        const auto& m = shapes[si].mesh;
        size_t offset = 0;
        for (size_t f = 0; f < m.num_face_vertices.size(); ++f, ++polygon) {
            ++face_number;
            const int group = named_groups ? group_of(shapes[si].name, polygon) : 0;
            const int n = m.num_face_vertices[f];
            if (offset + static_cast<size_t>(n) > m.indices.size())
                throw FormatError(path, "face " + std::to_string(face_number) + " is incomplete");
            if (n < 3)
                throw FormatError(path, "face " + std::to_string(face_number) + " has " + std::to_string(n) +
                                            " vertices, needs at least 3");
            if (n > 3 && !options.triangulate)
                throw FormatError(path, "face " + std::to_string(face_number) + " has " + std::to_string(n) +
                                            " vertices and triangulation is off");
            for (int c = 0; c < n; ++c) {
                const auto& idx = m.indices[offset + static_cast<size_t>(c)];
                if (idx.vertex_index < 0 || idx.vertex_index >= nv)
                    throw FormatError(path, "face " + std::to_string(face_number) + " refers to vertex " +
                                                std::to_string(idx.vertex_index + 1) + " of " + std::to_string(nv));
                uv_corners.emplace_back(idx.vertex_index, idx.texcoord_index);
                n_corners.emplace_back(idx.vertex_index, idx.normal_index);
            }
            const int a = m.indices[offset].vertex_index;
            for (int c = 1; c + 1 < n; ++c) {
                faces.emplace_back(a, m.indices[offset + static_cast<size_t>(c)].vertex_index,
                                   m.indices[offset + static_cast<size_t>(c) + 1].vertex_index);
                face_group.push_back(group);
            }
            offset += static_cast<size_t>(n);
        }
    }
    mesh.F.resize(static_cast<Eigen::Index>(faces.size()), 3);
    for (size_t i = 0; i < faces.size(); ++i) mesh.F.row(static_cast<Eigen::Index>(i)) = faces[i].transpose();

    per_vertex<2>(attrib.texcoords, uv_corners, nv, mesh.UV);
    per_vertex<3>(attrib.normals, n_corners, nv, mesh.N);

    if (named_groups) {
        mesh.face_group = Eigen::Map<const Eigen::VectorXi>(face_group.data(), static_cast<Eigen::Index>(face_group.size()));
        const auto diffuse = mtl_diffuse(path, found.mtllibs);
        if (!diffuse.empty()) {
            mesh.group_diffuse.assign(mesh.group_names.size(), std::nullopt);
            for (size_t g = 0; g < group_material.size(); ++g)
                if (const auto it = diffuse.find(group_material[g]); it != diffuse.end()) mesh.group_diffuse[g] = it->second;
        }
    }
    return mesh;
}

void write_obj(const std::filesystem::path& path, const Mesh& mesh) {
    const auto nv = mesh.V.rows();
    const bool has_uv = mesh.UV.rows() == nv && nv > 0;
    const bool has_n = mesh.N.rows() == nv && nv > 0;
    const bool has_groups = !mesh.group_names.empty() && mesh.face_group.size() == mesh.F.rows();
    for (Eigen::Index f = 0; f < mesh.F.rows(); ++f)
        for (int c = 0; c < 3; ++c)
            if (mesh.F(f, c) < 0 || mesh.F(f, c) >= nv)
                throw Error("write_obj " + path.string() + ": face " + std::to_string(f) + " refers to vertex " +
                            std::to_string(mesh.F(f, c)) + " of " + std::to_string(nv));
    std::string s;
    s.reserve(static_cast<size_t>(nv) * 40 + static_cast<size_t>(mesh.F.rows()) * 30);
    s += "# mofrag\n";
    for (Eigen::Index i = 0; i < nv; ++i) {
        s += "v ";
        put(s, mesh.V(i, 0)), s += ' ', put(s, mesh.V(i, 1)), s += ' ', put(s, mesh.V(i, 2)), s += '\n';
    }
    if (has_uv)
        for (Eigen::Index i = 0; i < nv; ++i) {
            s += "vt ";
            put(s, mesh.UV(i, 0)), s += ' ', put(s, mesh.UV(i, 1)), s += '\n';
        }
    if (has_n)
        for (Eigen::Index i = 0; i < nv; ++i) {
            s += "vn ";
            put(s, mesh.N(i, 0)), s += ' ', put(s, mesh.N(i, 1)), s += ' ', put(s, mesh.N(i, 2)), s += '\n';
        }
    int group = -1;
    for (Eigen::Index f = 0; f < mesh.F.rows(); ++f) {
        if (has_groups && mesh.face_group[f] != group) {
            group = mesh.face_group[f];
            s += "g ";
            s += (group >= 0 && group < static_cast<int>(mesh.group_names.size())) ? mesh.group_names[static_cast<size_t>(group)]
                                                                                  : std::string("default");
            s += '\n';
        }
        s += 'f';
        for (int c = 0; c < 3; ++c) {
            const std::string i = std::to_string(mesh.F(f, c) + 1);
            s += ' ';
            s += i;
            if (has_uv || has_n) s += '/';
            if (has_uv) s += i;
            if (has_n) s += '/' + i;
        }
        s += '\n';
    }
    std::ofstream out(path, std::ios::binary);
    if (!out) throw IoError(path, "cannot open for writing");
    out.write(s.data(), static_cast<std::streamsize>(s.size()));
    if (!out) throw IoError(path, "write failed");
}

}  // namespace mofrag::replay
