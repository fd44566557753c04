#include "viewer/renderer.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <limits>
#include <map>
#include <optional>
#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <glm/gtc/matrix_transform.hpp>
#include <glm/gtc/type_ptr.hpp>
#include <glm/mat4x4.hpp>
#include <vector>

#include "core/error.h"
#include "geometry/components.h"
#include "geometry/part_names.h"
#include "viewer/detail/gl.h"

namespace mofrag::viewer {

namespace gl {

static GLuint shader(GLenum kind, const char* source, const std::string& name) {
    GLuint s = glCreateShader(kind);
    glShaderSource(s, 1, &source, nullptr);
    glCompileShader(s);
    GLint ok = 0;
    glGetShaderiv(s, GL_COMPILE_STATUS, &ok);
    if (!ok) {
        char log[2048] = {};
        glGetShaderInfoLog(s, sizeof log, nullptr, log);
        glDeleteShader(s);
        throw Error("shader " + name + " does not compile: " + log);
    }
    return s;
}

GLuint program(const char* vertex_source, const char* fragment_source, const std::string& name) {
    GLuint vs = shader(GL_VERTEX_SHADER, vertex_source, name + ".vert");
    GLuint fs = shader(GL_FRAGMENT_SHADER, fragment_source, name + ".frag");
    GLuint p = glCreateProgram();
    glAttachShader(p, vs);
    glAttachShader(p, fs);
    glLinkProgram(p);
    glDeleteShader(vs);
    glDeleteShader(fs);
    GLint ok = 0;
    glGetProgramiv(p, GL_LINK_STATUS, &ok);
    if (!ok) {
        char log[2048] = {};
        glGetProgramInfoLog(p, sizeof log, nullptr, log);
        glDeleteProgram(p);
        throw Error("shader program " + name + " does not link: " + log);
    }
    return p;
}

}  // namespace gl

namespace {

const char* kMeshVert = R"(#version 330 core
layout(location = 0) in vec3 a_pos;
layout(location = 1) in vec3 a_normal;
uniform mat4 u_view;
uniform mat4 u_proj;
out vec3 v_normal;
out vec3 v_view_pos;
void main() {
    vec4 p = u_view * vec4(a_pos, 1.0);
    v_view_pos = p.xyz;
    v_normal = mat3(u_view) * a_normal;
    gl_Position = u_proj * p;
}
)";

const char* kMeshFrag = R"(#version 330 core
in vec3 v_normal;
in vec3 v_view_pos;
uniform vec3 u_color;
uniform int u_lit;
uniform int u_outward_ccw;  // 1: counter-clockwise triangles face out of the mesh
uniform int u_cavity;       // 1: the back of these faces is the inside of the skin
out vec4 o_color;
void main() {
    if (u_lit == 0) { o_color = vec4(u_color, 1.0); return; }
    vec3 n = normalize(v_normal);
    vec3 v = normalize(-v_view_pos);
    if (dot(n, v) < 0.0) n = -n;  // light whichever side is seen
    vec3 key = normalize(vec3(0.4, 0.6, 0.7));
    vec3 fill = normalize(vec3(-0.6, 0.1, 0.5));
    float d = max(dot(n, key), 0.0) * 0.75 + max(dot(n, fill), 0.0) * 0.25;
    // The inside of an open mesh (mouth interior, eye sockets, the neck cut) is seen from
    // its back: shade it dark so it reads as a cavity, not as more skin.
    if (u_cavity == 1 && gl_FrontFacing != (u_outward_ccw == 1)) {
        o_color = vec4(vec3(0.22, 0.07, 0.07) * (0.45 + 0.55 * d), 1.0);
        return;
    }
    vec3 h = normalize(key + v);
    float s = pow(max(dot(n, h), 0.0), 32.0) * 0.15;
    o_color = vec4(u_color * (0.22 + d) + vec3(s), 1.0);
}
)";

// Markers are screen-aligned point sprites shaded as spheres; `a_kind` 0 = solid sphere,
// 1 = hollow ring (occluded: the position is only where it was last seen), 2 = halo.
const char* kPointVert = R"(#version 330 core
layout(location = 0) in vec3 a_pos;
layout(location = 1) in vec3 a_color;
layout(location = 2) in float a_kind;
uniform mat4 u_view;
uniform mat4 u_proj;
uniform float u_radius;
uniform float u_viewport_h;
out vec3 v_color;
flat out int v_kind;
void main() {
    vec4 p = u_view * vec4(a_pos, 1.0);
    float r = u_radius * (a_kind > 1.5 ? 1.9 : 1.0);
    // Pull the sprite towards the eye by its radius so that a marker sitting on the skin
    // is not half buried in the mesh.
    vec3 towards_eye = normalize(-p.xyz);
    p.xyz += towards_eye * u_radius;
    gl_Position = u_proj * p;
    gl_PointSize = max(3.0, 2.0 * r * u_proj[1][1] * 0.5 * u_viewport_h / max(gl_Position.w, 1e-3));
    v_color = a_color;
    v_kind = int(a_kind + 0.5);
}
)";

const char* kPointFrag = R"(#version 330 core
in vec3 v_color;
flat in int v_kind;
out vec4 o_color;
void main() {
    vec2 q = gl_PointCoord * 2.0 - 1.0;
    float r2 = dot(q, q);
    if (r2 > 1.0) discard;
    if (v_kind == 1) {
        if (r2 < 0.42) discard;
        o_color = vec4(v_color, 1.0);
        return;
    }
    if (v_kind == 2) {
        if (r2 < 0.55) discard;
        o_color = vec4(1.0, 1.0, 1.0, 1.0);
        return;
    }
    vec3 n = vec3(q.x, -q.y, sqrt(1.0 - r2));
    float d = max(dot(n, normalize(vec3(0.35, 0.5, 0.8))), 0.0);
    o_color = vec4(v_color * (0.35 + 0.75 * d) + vec3(pow(d, 24.0) * 0.3), 1.0);
}
)";

const char* kLineVert = R"(#version 330 core
layout(location = 0) in vec3 a_pos;
layout(location = 1) in vec3 a_color;
uniform mat4 u_view;
uniform mat4 u_proj;
out vec3 v_color;
void main() {
    gl_Position = u_proj * u_view * vec4(a_pos, 1.0);
    v_color = a_color;
}
)";

const char* kLineFrag = R"(#version 330 core
in vec3 v_color;
out vec4 o_color;
void main() { o_color = vec4(v_color, 1.0); }
)";

Eigen::Matrix4f to_eigen(const glm::mat4& m) {
    Eigen::Matrix4f e;
    for (int c = 0; c < 4; ++c)
        for (int r = 0; r < 4; ++r) e(r, c) = m[c][r];
    return e;
}

struct Bounds {
    Eigen::Vector3f lo = Eigen::Vector3f::Constant(1e30f);
    Eigen::Vector3f hi = Eigen::Vector3f::Constant(-1e30f);
    bool empty() const { return lo.x() > hi.x(); }
    void add(const Eigen::Vector3f& p) {
        if (!p.allFinite()) return;
        lo = lo.cwiseMin(p);
        hi = hi.cwiseMax(p);
    }
    float size() const { return empty() ? 0.f : (hi - lo).maxCoeff(); }
};

// Mesh vertices go through the mesh pose one by one: the box of a rotated mesh is not the
// rotated box of the mesh.
Bounds scene_bounds(const ViewState& s) {
    Bounds b;
    auto add_vertex = [&](const Eigen::Vector3d& p) { b.add((s.mesh_pose ? *s.mesh_pose * p : p).cast<float>()); };
    if (s.V) {
        for (Eigen::Index i = 0; i < s.V->rows(); ++i) add_vertex(s.V->row(i).transpose().cast<double>());
    } else if (s.mesh) {
        for (Eigen::Index i = 0; i < s.mesh->V.rows(); ++i) add_vertex(s.mesh->V.row(i).transpose());
    }
    for (int i = 0; i < s.marker_count(); ++i)
        if (i < static_cast<int>(s.state.size()) && s.state[static_cast<size_t>(i)] != SampleState::Occluded)
            b.add(s.markers.row(i).transpose().cast<float>());
    if (b.empty())  // every marker occluded: their last known places still frame the view
        for (int i = 0; i < s.marker_count(); ++i) b.add(s.markers.row(i).transpose().cast<float>());
    return b;
}

/// Per face of `m`, its index into `colors` (filled here, the skin's first), or -1 for a face
/// not drawn (PartLook::drawn); eyeball faces by where they look (PartLook::eye).
std::vector<int> face_colors(const Mesh& m, std::vector<std::array<float, 3>>& colors) {
    const Eigen::Index nf = m.F.rows();
    const int nv = m.vertex_count();
    colors.assign(1, kSkinColor);
    auto color_index = [&colors](const std::array<float, 3>& c) {
        const auto at = std::find(colors.begin(), colors.end(), c);
        if (at == colors.end()) colors.push_back(c);
        return static_cast<int>(at - colors.begin());
    };
    std::vector<int> out(static_cast<size_t>(nf), 0);
    if (m.face_group.size() != nf || m.group_names.empty()) return out;
    std::vector<PartLook> looks;
    std::optional<std::array<float, 3>> pupil, iris, sclera;  // the mesh's own eye colours
    for (size_t g = 0; g < m.group_names.size(); ++g) {
        const auto diffuse = g < m.group_diffuse.size() ? m.group_diffuse[g] : std::nullopt;
        looks.push_back(part_look(m.group_names[g], diffuse));
        if (!looks.back().eye) continue;
        const PartLook named = part_look(m.group_names[g]);  // which eye part it is, by name
        auto& slot = named.rgb == part_look("pupil").rgb ? pupil : named.rgb == part_look("iris").rgb ? iris : sclera;
        if (!slot) slot = looks.back().rgb;
    }
    auto look_of = [&](Eigen::Index f) -> const PartLook* {
        const int g = m.face_group[f];
        return g >= 0 && g < static_cast<int>(looks.size()) ? &looks[static_cast<size_t>(g)] : nullptr;
    };
    // Eyeballs: the eye faces' pieces (faces sharing vertices), merged when their centres lie
    // within half the smaller one's radius (a sclera shell and the iris inside it).
    auto face_ok = [&](Eigen::Index f) {
        for (int k = 0; k < 3; ++k)
            if (m.F(f, k) < 0 || m.F(f, k) >= nv) return false;
        return true;
    };
    std::vector<Eigen::Index> eye_faces;
    for (Eigen::Index f = 0; f < nf; ++f) {
        const PartLook* look = look_of(f);
        if (look && look->eye && face_ok(f)) eye_faces.push_back(f);
    }
    const bool any_eye = !eye_faces.empty();
    Eigen::MatrixX3i eye_F(static_cast<Eigen::Index>(eye_faces.size()), 3);
    for (size_t k = 0; k < eye_faces.size(); ++k) eye_F.row(static_cast<Eigen::Index>(k)) = m.F.row(eye_faces[k]);
    const std::vector<int> eye_piece = geometry::vertex_components(std::max(nv, 0), eye_F);
    auto root = [&eye_piece](int v) { return eye_piece[static_cast<size_t>(v)]; };
    struct Ball {
        Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
        Eigen::Vector3d hi = -lo;
        Eigen::Vector3d centre() const { return 0.5 * (lo + hi); }
        double radius() const { return 0.5 * (hi - lo).maxCoeff(); }
        int eye = -1;  // the eyeball it belongs to
    };
    std::map<int, Ball> pieces;
    if (any_eye)
        for (Eigen::Index f = 0; f < nf; ++f) {
            const PartLook* look = look_of(f);
            if (!look || !look->eye || !face_ok(f)) continue;
            Ball& b = pieces[root(m.F(f, 0))];
            for (int k = 0; k < 3; ++k) {
                b.lo = b.lo.cwiseMin(m.V.row(m.F(f, k)).transpose());
                b.hi = b.hi.cwiseMax(m.V.row(m.F(f, k)).transpose());
            }
        }
    std::vector<Ball> eyes;  // per eyeball: the biggest piece (the outer shell)
    for (auto& [r, b] : pieces) {
        for (size_t e = 0; e < eyes.size() && b.eye < 0; ++e)
            if ((eyes[e].centre() - b.centre()).norm() < 0.5 * std::min(eyes[e].radius(), b.radius())) {
                b.eye = static_cast<int>(e);
                if (b.radius() > eyes[e].radius()) eyes[e] = b;
            }
        if (b.eye < 0) {
            b.eye = static_cast<int>(eyes.size());
            eyes.push_back(b);
        }
    }
    // Lashes: a scanned head's lash cards show only through a transparent texture beyond
    // their roots; drawn opaque whole they read as a dark band round the eye. Their faces are
    // drawn where they touch the lid: every corner within kLashReach (mesh units, mm) of a
    // skin vertex.
    constexpr double kLashReach = 2.0;
    auto is_lash = [&](Eigen::Index f) {
        const int g = m.face_group[f];
        return g >= 0 && g < static_cast<int>(m.group_names.size()) &&
               geometry::classify_part(m.group_names[static_cast<size_t>(g)]).lash;
    };
    std::vector<char> lash_vertex(static_cast<size_t>(std::max(nv, 0)), 0), skin_vertex(lash_vertex);
    Eigen::Vector3d lash_lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity()), lash_hi = -lash_lo;
    for (Eigen::Index f = 0; f < nf; ++f) {
        if (!face_ok(f)) continue;
        const PartLook* look = look_of(f);
        const bool lash = is_lash(f);
        const bool skin = !look || (look->drawn && !look->eye && look->rgb == kSkinColor);
        for (int k = 0; k < 3; ++k) {
            const int v = m.F(f, k);
            if (lash) {
                lash_vertex[static_cast<size_t>(v)] = 1;
                lash_lo = lash_lo.cwiseMin(m.V.row(v).transpose());
                lash_hi = lash_hi.cwiseMax(m.V.row(v).transpose());
            } else if (skin) {
                skin_vertex[static_cast<size_t>(v)] = 1;
            }
        }
    }
    std::vector<char> on_lid(lash_vertex.size(), 0);
    if (lash_lo.x() <= lash_hi.x()) {
        std::vector<int> near_skin;
        for (int v = 0; v < nv; ++v)
            if (skin_vertex[static_cast<size_t>(v)] && (m.V.row(v).transpose().array() >= lash_lo.array() - kLashReach).all() &&
                (m.V.row(v).transpose().array() <= lash_hi.array() + kLashReach).all())
                near_skin.push_back(v);
        for (int v = 0; v < nv; ++v) {
            if (!lash_vertex[static_cast<size_t>(v)]) continue;
            for (int u : near_skin)
                if ((m.V.row(u) - m.V.row(v)).squaredNorm() <= kLashReach * kLashReach) {
                    on_lid[static_cast<size_t>(v)] = 1;
                    break;
                }
        }
    }
    const double cos_pupil = std::cos(kPupilDeg * M_PI / 180), cos_iris = std::cos(kIrisDeg * M_PI / 180);
    for (Eigen::Index f = 0; f < nf; ++f) {
        const PartLook* look = look_of(f);
        if (!look) continue;
        if (!look->drawn || (is_lash(f) && face_ok(f) &&
                             !(on_lid[static_cast<size_t>(m.F(f, 0))] && on_lid[static_cast<size_t>(m.F(f, 1))] &&
                               on_lid[static_cast<size_t>(m.F(f, 2))]))) {
            out[static_cast<size_t>(f)] = -1;
            continue;
        }
        if (!look->eye || !face_ok(f)) {
            out[static_cast<size_t>(f)] = color_index(look->rgb);
            continue;
        }
        const Ball& eye = eyes[static_cast<size_t>(pieces[root(m.F(f, 0))].eye)];
        const Eigen::Vector3d c = (m.V.row(m.F(f, 0)) + m.V.row(m.F(f, 1)) + m.V.row(m.F(f, 2))).transpose() / 3.0;
        const Eigen::Vector3d d = c - eye.centre();
        const double cos_front = d.norm() > 0 ? d.z() / d.norm() : -1;
        const std::array<float, 3> rgb = cos_front >= cos_pupil ? pupil.value_or(part_look("pupil").rgb)
                                         : cos_front >= cos_iris ? iris.value_or(part_look("iris").rgb)
                                                                 : sclera.value_or(part_look("sclera").rgb);
        out[static_cast<size_t>(f)] = color_index(rgb);
    }
    return out;
}

}  // namespace

std::array<float, 3> state_color(SampleState s) {
    switch (s) {
        case SampleState::Measured: return {0.15f, 0.85f, 0.25f};
        case SampleState::Predicted: return {0.95f, 0.85f, 0.10f};
        case SampleState::Filled: return {0.20f, 0.45f, 1.00f};
        case SampleState::Rejected: return {0.95f, 0.15f, 0.90f};
        case SampleState::Occluded: return {0.95f, 0.12f, 0.10f};
    }
    return {1, 1, 1};
}

PartLook part_look(std::string_view group_name, const std::optional<std::array<float, 3>>& diffuse) {
    const geometry::PartClass c = geometry::classify_part(group_name);
    PartLook look;
    if (c.hidden_eye())
        look.drawn = false;
    else if (c.teeth)
        look.rgb = {0.92f, 0.89f, 0.80f};
    else if (c.gum || c.tongue)
        look.rgb = {0.70f, 0.34f, 0.34f};
    else if (c.lash)
        look.rgb = {0.16f, 0.11f, 0.08f};
    else if (c.pupil)
        look.rgb = {0.03f, 0.03f, 0.03f}, look.eye = true;
    else if (c.iris)
        look.rgb = {0.36f, 0.22f, 0.11f}, look.eye = true;
    else if (c.sclera || c.eyeball)
        look.rgb = {0.92f, 0.91f, 0.87f}, look.eye = true;
    if (diffuse) look.rgb = *diffuse;
    return look;
}

std::array<float, 3> part_color(std::string_view group_name) { return part_look(group_name).rgb; }

bool RenderOptions::valid(std::string* why) const {
    if (!(marker_radius_mm >= 0) || !std::isfinite(marker_radius_mm)) {
        if (why) *why = "marker radius must be ≥ 0 mm";
        return false;
    }
    if (surface_steps < 1 || surface_steps > 32) {
        if (why) *why = "surface steps must be 1..32";
        return false;
    }
    for (float c : background)
        if (!(c >= 0 && c <= 1)) {
            if (why) *why = "background colour components must be in [0, 1]";
            return false;
        }
    return true;
}

std::optional<UpAxis> up_axis_from_name(std::string_view name) {
    if (name == "auto") return UpAxis::Auto;
    if (name == "y") return UpAxis::Y;
    if (name == "z") return UpAxis::Z;
    return std::nullopt;
}

std::optional<CameraView> camera_view_from_name(std::string_view name) {
    if (name == "front") return CameraView::Front;
    if (name == "side") return CameraView::Side;
    if (name == "three-quarter") return CameraView::ThreeQuarter;
    return std::nullopt;
}

namespace {

// v without its component along unit u, normalised; nullopt when v is (nearly) along u.
std::optional<Eigen::Vector3d> across(const Eigen::Vector3d& v, const Eigen::Vector3d& u) {
    const Eigen::Vector3d w = v - v.dot(u) * u;
    if (!(w.norm() > 1e-6)) return std::nullopt;
    return w.normalized();
}

double median(std::vector<double> x) {
    if (x.empty()) return 0;
    std::nth_element(x.begin(), x.begin() + static_cast<std::ptrdiff_t>(x.size() / 2), x.end());
    return x[x.size() / 2];
}

// What the camera frames and reads the shape from: the posed mesh, else the markers that are
// not far from the others (a stray reflection or a lab marker must not shrink the face).
std::vector<Eigen::Vector3d> framed_points(const ViewState& s, bool* mesh) {
    std::vector<Eigen::Vector3d> pts;
    auto add_vertex = [&](const Eigen::Vector3d& p) {
        const Eigen::Vector3d q = s.mesh_pose ? Eigen::Vector3d(*s.mesh_pose * p) : p;
        if (q.allFinite()) pts.push_back(q);
    };
    if (s.V) {
        for (Eigen::Index i = 0; i < s.V->rows(); ++i) add_vertex(s.V->row(i).transpose().cast<double>());
    } else if (s.mesh) {
        for (Eigen::Index i = 0; i < s.mesh->V.rows(); ++i) add_vertex(s.mesh->V.row(i).transpose());
    }
    *mesh = !pts.empty();
    if (*mesh) return pts;
    for (int pass = 0; pass < 2 && pts.empty(); ++pass)  // every marker occluded: their last places
        for (int i = 0; i < s.marker_count(); ++i) {
            const bool seen = i < static_cast<int>(s.state.size()) && s.state[static_cast<size_t>(i)] != SampleState::Occluded;
            if ((seen || pass == 1) && s.markers.row(i).allFinite()) pts.push_back(s.markers.row(i).transpose());
        }
    if (pts.size() < 4) return pts;
    Eigen::Vector3d mid;
    for (int d = 0; d < 3; ++d) {
        std::vector<double> x;
        for (const auto& p : pts) x.push_back(p[d]);
        mid[d] = median(x);
    }
    std::vector<double> dist;
    for (const auto& p : pts) dist.push_back((p - mid).norm());
    const double m = median(dist);
    std::vector<Eigen::Vector3d> kept;
    for (size_t i = 0; i < pts.size(); ++i)
        if (!(m > 0) || dist[i] <= 4 * m) kept.push_back(pts[i]);
    return kept;
}

Eigen::Matrix3d covariance(const std::vector<Eigen::Vector3d>& pts, Eigen::Vector3d* mean) {
    Eigen::Vector3d c = Eigen::Vector3d::Zero();
    for (const auto& p : pts) c += p;
    c /= static_cast<double>(std::max<size_t>(pts.size(), 1));
    Eigen::Matrix3d C = Eigen::Matrix3d::Zero();
    for (const auto& p : pts) C += (p - c) * (p - c).transpose();
    *mean = c;
    return C;
}

// +Y or +Z, whichever is nearer to the longest principal axis of the points.
Eigen::Vector3d up_from_shape(const std::vector<Eigen::Vector3d>& pts) {
    if (pts.size() < 3) return Eigen::Vector3d::UnitY();
    Eigen::Vector3d c;
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(covariance(pts, &c));
    const Eigen::Vector3d e = es.eigenvectors().col(2);
    return std::abs(e.z()) > std::abs(e.y()) ? Eigen::Vector3d::UnitZ() : Eigen::Vector3d::UnitY();
}

// The horizontal axis of least spread, signed so that the middle of the points stands out in
// front of their edges (a face is convex).
std::optional<Eigen::Vector3d> front_from_markers(const std::vector<Eigen::Vector3d>& pts, const Eigen::Vector3d& up) {
    if (pts.size() < 3) return std::nullopt;
    Eigen::Vector3d c;
    const Eigen::Matrix3d C = covariance(pts, &c);
    const Eigen::Vector3d a = across(std::abs(up.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY(), up).value();
    const Eigen::Vector3d b = up.cross(a);
    Eigen::Matrix2d H;
    H << a.dot(C * a), a.dot(C * b), b.dot(C * a), b.dot(C * b);
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(H);
    const Eigen::Vector2d e = es.eigenvectors().col(0);
    const Eigen::Vector3d d = (e[0] * a + e[1] * b).normalized();
    double mt = 0, mr = 0;
    std::vector<std::pair<double, double>> tr;
    for (const auto& p : pts) {
        const Eigen::Vector3d q = p - c;
        const double t = q.dot(d), r2 = q.squaredNorm() - t * t;
        tr.emplace_back(t, r2);
        mt += t;
        mr += r2;
    }
    mt /= static_cast<double>(tr.size());
    mr /= static_cast<double>(tr.size());
    double cov = 0;
    for (const auto& [t, r2] : tr) cov += (t - mt) * (r2 - mr);
    return cov <= 0 ? d : Eigen::Vector3d(-d);
}

// The display axis (±X, ±Y, ±Z) nearest to the way from the chin and lower-lip markers to
// the forehead and brow markers, when the layout has both.
std::optional<Eigen::Vector3d> up_from_groups(const ViewState& s) {
    if (!s.layout || s.layout->size() != s.marker_count()) return std::nullopt;
    Eigen::Vector3d hi = Eigen::Vector3d::Zero(), lo = Eigen::Vector3d::Zero();
    int nh = 0, nl = 0;
    for (int i = 0; i < s.marker_count(); ++i) {
        if (i >= static_cast<int>(s.state.size()) || s.state[static_cast<size_t>(i)] == SampleState::Occluded) continue;
        if (!s.markers.row(i).allFinite()) continue;
        const MarkerGroup g = (*s.layout)[i].group;
        if (g == MarkerGroup::Forehead || g == MarkerGroup::Brow) hi += s.markers.row(i).transpose(), ++nh;
        if (g == MarkerGroup::Chin || g == MarkerGroup::LipLower) lo += s.markers.row(i).transpose(), ++nl;
    }
    if (nh == 0 || nl == 0) return std::nullopt;
    const Eigen::Vector3d d = hi / nh - lo / nl;
    if (!(d.norm() > 0)) return std::nullopt;
    Eigen::Index axis = 0;
    d.cwiseAbs().maxCoeff(&axis);
    Eigen::Vector3d up = Eigen::Vector3d::Zero();
    up[axis] = d[axis] > 0 ? 1 : -1;
    return up;
}

}  // namespace

Camera Camera::framing(const ViewState& s, UpAxis up_axis, CameraView view) {
    Camera c;
    bool mesh = false;
    const std::vector<Eigen::Vector3d> pts = framed_points(s, &mesh);
    if (pts.empty()) return c;
    Bounds b;
    for (const auto& p : pts) b.add(p.cast<float>());
    c.target = 0.5f * (b.lo + b.hi);
    float radius = std::max(0.5f * (b.hi - b.lo).norm(), 1e-3f);
    c.distance_mm = radius / std::sin(0.5f * c.fov_y_deg * 3.14159265f / 180.f) * 0.92f;

    const Eigen::Matrix3d R = s.mesh_pose ? Eigen::Matrix3d(s.mesh_pose->rotation()) : Eigen::Matrix3d::Identity();
    std::optional<Eigen::Vector3d> up, front;
    if (up_axis == UpAxis::Y) up = Eigen::Vector3d::UnitY();
    if (up_axis == UpAxis::Z) up = Eigen::Vector3d::UnitZ();
    if (mesh && s.mesh_pose) {  // rule 1
        if (!up) up = R * Eigen::Vector3d::UnitY();
        front = across(R * Eigen::Vector3d::UnitZ(), *up);
    }
    if (!up) up = up_from_groups(s);  // rule 2
    if (!up) up = s.up && s.up->norm() > 0 ? s.up->normalized() : up_from_shape(pts);  // rule 3
    if (!front && mesh && !s.mesh_pose)  // rule 3: a mesh in its own space
        front = across(up->z() > 0.9 ? Eigen::Vector3d(-Eigen::Vector3d::UnitY()) : Eigen::Vector3d::UnitZ(), *up);
    if (!front) front = front_from_markers(pts, *up);
    if (!front) front = across(Eigen::Vector3d::UnitZ(), *up);
    if (!front) front = across(Eigen::Vector3d::UnitX(), *up);
    c.up = up->cast<float>();
    c.front = front->cast<float>();
    c.yaw_deg = view == CameraView::Side ? 90.f : view == CameraView::ThreeQuarter ? 45.f : 0.f;
    return c;
}

Eigen::Vector3f Camera::eye() const {
    float yaw = yaw_deg * 3.14159265f / 180.f;
    float pitch = std::clamp(pitch_deg, -89.f, 89.f) * 3.14159265f / 180.f;
    const Eigen::Vector3f u = up.normalized();
    Eigen::Vector3f f = front - front.dot(u) * u;
    f = f.norm() > 1e-6f ? f.normalized() : (std::abs(u.z()) < 0.9f ? Eigen::Vector3f::UnitZ() : Eigen::Vector3f::UnitX());
    const Eigen::Vector3f left = u.cross(f);  // the subject's left (+X for +Y up, +Z front)
    Eigen::Vector3f dir = std::sin(yaw) * std::cos(pitch) * left + std::sin(pitch) * u + std::cos(yaw) * std::cos(pitch) * f;
    return target + distance_mm * dir;
}

Eigen::Matrix4f Camera::view() const {
    Eigen::Vector3f e = eye();
    const Eigen::Vector3f u = up.normalized();
    return to_eigen(glm::lookAt(glm::vec3(e.x(), e.y(), e.z()), glm::vec3(target.x(), target.y(), target.z()),
                                glm::vec3(u.x(), u.y(), u.z())));
}

Eigen::Matrix4f Camera::projection(float aspect) const {
    float near_mm = std::max(distance_mm * 0.01f, 0.01f);
    float far_mm = distance_mm * 10.f + 1.f;
    return to_eigen(glm::perspective(glm::radians(fov_y_deg), std::max(aspect, 1e-3f), near_mm, far_mm));
}

struct Renderer::Impl {
    GLuint mesh_prog = 0, point_prog = 0, line_prog = 0;
    GLuint mesh_vao = 0, mesh_vbo_pos = 0, mesh_vbo_nrm = 0, mesh_ibo = 0;
    GLuint point_vao = 0, point_vbo = 0;
    GLuint line_vao = 0, line_vbo = 0;
    GLsizei mesh_index_count = 0;
    // The index buffer holds the faces part by part: each run is drawn in its part's colour.
    struct PartRun {
        GLsizei first = 0, count = 0;
        std::array<float, 3> rgb = kSkinColor;
        bool cavity = true;  // skin: its back is an inside (mouth, eye sockets), shaded dark
    };
    std::vector<PartRun> part_runs;
    std::shared_ptr<const Mesh> uploaded_mesh;
    std::shared_ptr<const Eigen::MatrixX3f> uploaded_V;
    bool uploaded_rest = false;
    bool outward_ccw = true;
    double upload_ms = 0;
    GLsizeiptr buffer_bytes = 0;  // size of the position / normal buffers' storage
    std::vector<float> pos, nrm, points, lines;
    std::vector<std::pair<int, int>> edges;
    Eigen::Matrix4f view_proj = Eigen::Matrix4f::Identity();
    int width = 1, height = 1;

    Impl() {
        mesh_prog = gl::program(kMeshVert, kMeshFrag, "mesh");
        point_prog = gl::program(kPointVert, kPointFrag, "markers");
        line_prog = gl::program(kLineVert, kLineFrag, "lines");
        glGenVertexArrays(1, &mesh_vao);
        glGenBuffers(1, &mesh_vbo_pos);
        glGenBuffers(1, &mesh_vbo_nrm);
        glGenBuffers(1, &mesh_ibo);
        glBindVertexArray(mesh_vao);
        glBindBuffer(GL_ARRAY_BUFFER, mesh_vbo_pos);
        glVertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, 0, nullptr);
        glEnableVertexAttribArray(0);
        glBindBuffer(GL_ARRAY_BUFFER, mesh_vbo_nrm);
        glVertexAttribPointer(1, 3, GL_FLOAT, GL_FALSE, 0, nullptr);
        glEnableVertexAttribArray(1);
        glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, mesh_ibo);

        glGenVertexArrays(1, &point_vao);
        glGenBuffers(1, &point_vbo);
        glBindVertexArray(point_vao);
        glBindBuffer(GL_ARRAY_BUFFER, point_vbo);
        glVertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, 7 * sizeof(float), nullptr);
        glEnableVertexAttribArray(0);
        glVertexAttribPointer(1, 3, GL_FLOAT, GL_FALSE, 7 * sizeof(float), reinterpret_cast<void*>(3 * sizeof(float)));
        glEnableVertexAttribArray(1);
        glVertexAttribPointer(2, 1, GL_FLOAT, GL_FALSE, 7 * sizeof(float), reinterpret_cast<void*>(6 * sizeof(float)));
        glEnableVertexAttribArray(2);

        glGenVertexArrays(1, &line_vao);
        glGenBuffers(1, &line_vbo);
        glBindVertexArray(line_vao);
        glBindBuffer(GL_ARRAY_BUFFER, line_vbo);
        glVertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, 6 * sizeof(float), nullptr);
        glEnableVertexAttribArray(0);
        glVertexAttribPointer(1, 3, GL_FLOAT, GL_FALSE, 6 * sizeof(float), reinterpret_cast<void*>(3 * sizeof(float)));
        glEnableVertexAttribArray(1);
        glBindVertexArray(0);
    }

    ~Impl() {
        GLuint buffers[] = {mesh_vbo_pos, mesh_vbo_nrm, mesh_ibo, point_vbo, line_vbo};
        glDeleteBuffers(5, buffers);
        GLuint vaos[] = {mesh_vao, point_vao, line_vao};
        glDeleteVertexArrays(3, vaos);
        glDeleteProgram(mesh_prog);
        glDeleteProgram(point_prog);
        glDeleteProgram(line_prog);
    }

    // Uploads topology when the mesh changes and positions + normals when V changes. Both
    // stay in mesh space: the mesh pose is applied when drawing.
    void upload_mesh(const ViewState& s) {
        if (!s.mesh || s.mesh->F.rows() == 0) {
            mesh_index_count = 0;
            uploaded_mesh.reset();
            uploaded_V.reset();
            return;
        }
        const Mesh& m = *s.mesh;
        const bool use_V = s.V && s.V->rows() == m.vertex_count();
        if (uploaded_mesh != s.mesh)
            upload_topology(s.mesh);
        else if ((use_V && uploaded_V == s.V) || (!use_V && uploaded_rest))
            return;
        for (int i = 0; i < m.vertex_count(); ++i)
            for (int k = 0; k < 3; ++k)
                pos[static_cast<size_t>(3 * i + k)] = use_V ? (*s.V)(i, k) : static_cast<float>(m.V(i, k));
        vertex_normals(m);
        // Storage is allocated once per topology; later frames only overwrite it.
        const auto bytes = static_cast<GLsizeiptr>(pos.size() * sizeof(float));
        const bool allocate = buffer_bytes != bytes;
        for (auto [vbo, data] : {std::pair{mesh_vbo_pos, pos.data()}, std::pair{mesh_vbo_nrm, nrm.data()}}) {
            glBindBuffer(GL_ARRAY_BUFFER, vbo);
            if (allocate)
                glBufferData(GL_ARRAY_BUFFER, bytes, data, GL_DYNAMIC_DRAW);
            else
                glBufferSubData(GL_ARRAY_BUFFER, 0, bytes, data);
        }
        buffer_bytes = bytes;
        uploaded_V = use_V ? s.V : nullptr;
        uploaded_rest = !use_V;
    }

    // Index buffer of the valid faces, and which winding faces out of the rest shape.
    void upload_topology(const std::shared_ptr<const Mesh>& mesh) {
        const Mesh& m = *mesh;
        const int n = m.vertex_count();
        std::vector<std::uint32_t> idx;
        idx.reserve(static_cast<size_t>(m.F.rows()) * 3);
        // Faces by colour (the skin's first), in file order within one colour.
        std::vector<std::array<float, 3>> colors;
        const std::vector<int> color_of = face_colors(m, colors);
        part_runs.clear();
        for (int c = 0; c < static_cast<int>(colors.size()); ++c) {
            const auto first = static_cast<GLsizei>(idx.size());
            for (Eigen::Index f = 0; f < m.F.rows(); ++f) {
                if (color_of[static_cast<size_t>(f)] != c) continue;
                bool ok = true;
                for (int k = 0; k < 3; ++k) ok = ok && m.F(f, k) >= 0 && m.F(f, k) < n;
                if (!ok) continue;  // a broken face is skipped, not drawn out of bounds
                for (int k = 0; k < 3; ++k) idx.push_back(static_cast<std::uint32_t>(m.F(f, k)));
            }
            const auto count = static_cast<GLsizei>(idx.size()) - first;
            // The parts (eyes, teeth, lashes) look the same from both sides: a lash is a thin
            // card, and an eyeball's or a tooth's back is never the skin's inside.
            if (count > 0) part_runs.push_back({first, count, colors[static_cast<size_t>(c)], c == 0});
        }
        glBindVertexArray(mesh_vao);
        glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, mesh_ibo);
        glBufferData(GL_ELEMENT_ARRAY_BUFFER, static_cast<GLsizeiptr>(idx.size() * sizeof(std::uint32_t)), idx.data(),
                     GL_STATIC_DRAW);
        mesh_index_count = static_cast<GLsizei>(idx.size());
        // Which winding faces out: the area-weighted normals of an outward-wound shell
        // point away from its centroid (sum of n · (c_f − c) > 0), for closed and open
        // (face-like) meshes alike.
        const Eigen::RowVector3d centroid = m.V.colwise().mean();
        double outward = 0;
        for (size_t t = 0; t + 2 < idx.size(); t += 3) {
            const Eigen::RowVector3d a = m.V.row(idx[t]), b = m.V.row(idx[t + 1]), c = m.V.row(idx[t + 2]);
            outward += (b - a).cross(c - a).dot((a + b + c) / 3.0 - centroid);
        }
        outward_ccw = !(outward < 0);
        uploaded_mesh = mesh;
        uploaded_V.reset();
        uploaded_rest = false;
        pos.assign(static_cast<size_t>(n) * 3, 0.f);
        nrm.assign(static_cast<size_t>(n) * 3, 0.f);
    }

    // Area-weighted normals from the current positions `pos` (the cross product's length is
    // twice the area), recomputed per frame because the face deforms.
    void vertex_normals(const Mesh& m) {
        const int n = m.vertex_count();
        std::fill(nrm.begin(), nrm.end(), 0.f);
        for (Eigen::Index f = 0; f < m.F.rows(); ++f) {
            int a = m.F(f, 0), b = m.F(f, 1), c = m.F(f, 2);
            if (a < 0 || b < 0 || c < 0 || a >= n || b >= n || c >= n) continue;
            const float* pa = &pos[static_cast<size_t>(3 * a)];
            const float* pb = &pos[static_cast<size_t>(3 * b)];
            const float* pc = &pos[static_cast<size_t>(3 * c)];
            float e1[3] = {pb[0] - pa[0], pb[1] - pa[1], pb[2] - pa[2]};
            float e2[3] = {pc[0] - pa[0], pc[1] - pa[1], pc[2] - pa[2]};
            float x = e1[1] * e2[2] - e1[2] * e2[1];
            float y = e1[2] * e2[0] - e1[0] * e2[2];
            float z = e1[0] * e2[1] - e1[1] * e2[0];
            for (int v : {a, b, c}) {
                nrm[static_cast<size_t>(3 * v)] += x;
                nrm[static_cast<size_t>(3 * v + 1)] += y;
                nrm[static_cast<size_t>(3 * v + 2)] += z;
            }
        }
        for (int i = 0; i < n; ++i) {
            float* p = &nrm[static_cast<size_t>(3 * i)];
            float l = std::sqrt(p[0] * p[0] + p[1] * p[1] + p[2] * p[2]);
            if (l > 0) {
                p[0] /= l;
                p[1] /= l;
                p[2] /= l;
            }
        }
    }

    void use_program(GLuint prog, const Eigen::Matrix4f& model_view, const Eigen::Matrix4f& proj) const {
        glUseProgram(prog);
        glUniformMatrix4fv(glGetUniformLocation(prog, "u_view"), 1, GL_FALSE, model_view.data());
        glUniformMatrix4fv(glGetUniformLocation(prog, "u_proj"), 1, GL_FALSE, proj.data());
    }

    // Shaded and / or wireframe mesh; `model_view` carries the mesh pose. The shaders take
    // it as their view matrix: a rigid pose keeps lengths, so the normals need no
    // inverse-transpose, and a mirroring pose swaps which winding faces out.
    void draw_mesh(const RenderOptions& o, const Eigen::Matrix4f& model_view, const Eigen::Matrix4f& proj,
                   bool mirrored) {
        use_program(mesh_prog, model_view, proj);
        glBindVertexArray(mesh_vao);
        GLint color = glGetUniformLocation(mesh_prog, "u_color");
        GLint lit = glGetUniformLocation(mesh_prog, "u_lit");
        GLint cavity = glGetUniformLocation(mesh_prog, "u_cavity");
        glUniform1i(cavity, 1);
        glUniform1i(glGetUniformLocation(mesh_prog, "u_outward_ccw"), outward_ccw != mirrored ? 1 : 0);
        if (o.mesh) {
            glEnable(GL_POLYGON_OFFSET_FILL);
            glPolygonOffset(1.f, 1.f);
            glUniform1i(lit, 1);
            glPolygonMode(GL_FRONT_AND_BACK, GL_FILL);
            for (const PartRun& run : part_runs) {
                glUniform3f(color, run.rgb[0], run.rgb[1], run.rgb[2]);
                glUniform1i(cavity, run.cavity ? 1 : 0);
                glDrawElements(GL_TRIANGLES, run.count, GL_UNSIGNED_INT,
                               reinterpret_cast<const void*>(static_cast<std::uintptr_t>(run.first) * sizeof(std::uint32_t)));
            }
            glDisable(GL_POLYGON_OFFSET_FILL);
        }
        if (o.wireframe) {
            glUniform3f(color, 0.25f, 0.22f, 0.20f);
            if (!o.mesh) glUniform3f(color, 0.75f, 0.75f, 0.78f);
            glUniform1i(lit, 0);
            glPolygonMode(GL_FRONT_AND_BACK, GL_LINE);
            glDrawElements(GL_TRIANGLES, mesh_index_count, GL_UNSIGNED_INT, nullptr);
            glPolygonMode(GL_FRONT_AND_BACK, GL_FILL);
        }
    }

    void add_line(const Eigen::Vector3f& a, const Eigen::Vector3f& b, const std::array<float, 3>& c) {
        if (!a.allFinite() || !b.allFinite()) return;
        for (const auto* p : {&a, &b}) lines.insert(lines.end(), {p->x(), p->y(), p->z(), c[0], c[1], c[2]});
    }

    // Iso-lines of each cubic Bézier sub-patch on a barycentric grid of n steps: lines of
    // constant u, v and w, in the patches' own (mesh) space. Evaluated per frame; a few
    // hundred patches are cheap.
    void add_surface_lines(const std::vector<Eigen::Matrix<float, 10, 3>>& surface, int n) {
        static constexpr int E[10][3] = {{3, 0, 0}, {2, 1, 0}, {2, 0, 1}, {1, 2, 0}, {1, 1, 1},
                                         {1, 0, 2}, {0, 3, 0}, {0, 2, 1}, {0, 1, 2}, {0, 0, 3}};
        static constexpr float C[10] = {1, 3, 3, 3, 6, 3, 1, 3, 3, 1};
        const std::array<float, 3> colour{0.98f, 0.62f, 0.18f};
        auto eval = [&](const Eigen::Matrix<float, 10, 3>& b, int i, int j) {
            const float u = static_cast<float>(i) / static_cast<float>(n);
            const float v = static_cast<float>(j) / static_cast<float>(n);
            const float w = std::max(0.f, 1.f - u - v);
            const float pu[4] = {1, u, u * u, u * u * u}, pv[4] = {1, v, v * v, v * v * v},
                        pw[4] = {1, w, w * w, w * w * w};
            Eigen::Vector3f p = Eigen::Vector3f::Zero();
            for (int k = 0; k < 10; ++k) p += C[k] * pu[E[k][0]] * pv[E[k][1]] * pw[E[k][2]] * b.row(k).transpose();
            return p;
        };
        for (const auto& b : surface) {
            if (!b.allFinite()) continue;
            for (int i = 0; i <= n; ++i)
                for (int j = 0; i + j <= n; ++j) {
                    const Eigen::Vector3f p = eval(b, i, j);
                    if (i + j + 1 <= n) {
                        add_line(p, eval(b, i + 1, j), colour);  // constant v
                        add_line(p, eval(b, i, j + 1), colour);  // constant u
                        add_line(eval(b, i + 1, j), eval(b, i, j + 1), colour);  // constant w
                    }
                }
        }
    }

    // Edges of the control triangulation between the first `nm` markers (display space).
    void add_control_edges(const ViewState& s, const Eigen::MatrixX3i& T, int nm) {
        edges.clear();
        for (Eigen::Index t = 0; t < T.rows(); ++t)
            for (int k = 0; k < 3; ++k) {
                int a = T(t, k), b = T(t, (k + 1) % 3);
                if (a < 0 || b < 0 || a >= nm || b >= nm || a == b) continue;
                edges.emplace_back(std::min(a, b), std::max(a, b));
            }
        std::sort(edges.begin(), edges.end());
        edges.erase(std::unique(edges.begin(), edges.end()), edges.end());
        for (auto [a, b] : edges) {
            bool ok = s.state[static_cast<size_t>(a)] != SampleState::Occluded &&
                      s.state[static_cast<size_t>(b)] != SampleState::Occluded;
            add_line(s.markers.row(a).transpose().cast<float>(), s.markers.row(b).transpose().cast<float>(),
                     ok ? std::array<float, 3>{0.55f, 0.80f, 0.95f} : std::array<float, 3>{0.45f, 0.30f, 0.30f});
        }
    }

    void add_head_axes(const Eigen::Isometry3d& head, float len) {
        Eigen::Vector3f origin = head.translation().cast<float>();
        Eigen::Matrix3f R = head.linear().cast<float>();
        add_line(origin, origin + len * R.col(0), {1.f, 0.2f, 0.2f});
        add_line(origin, origin + len * R.col(1), {0.2f, 1.f, 0.2f});
        add_line(origin, origin + len * R.col(2), {0.3f, 0.5f, 1.f});
    }

    // `lines` holds the surface's vertices (mesh space, drawn with `surface_view`) first and
    // then the display-space ones (drawn with `view`).
    void draw_lines(size_t surface_floats, const Eigen::Matrix4f& surface_view, const Eigen::Matrix4f& view,
                    const Eigen::Matrix4f& proj) {
        if (lines.empty()) return;
        // Control edges are chords under a curved skin: draw them over the mesh so the
        // operator always sees the triangulation.
        glDisable(GL_DEPTH_TEST);
        glBindVertexArray(line_vao);
        glBindBuffer(GL_ARRAY_BUFFER, line_vbo);
        glBufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(lines.size() * sizeof(float)), lines.data(),
                     GL_STREAM_DRAW);
        const auto surface_vertices = static_cast<GLsizei>(surface_floats / 6);
        const auto all_vertices = static_cast<GLsizei>(lines.size() / 6);
        if (surface_vertices > 0) {
            use_program(line_prog, surface_view, proj);
            glDrawArrays(GL_LINES, 0, surface_vertices);
        }
        if (all_vertices > surface_vertices) {
            use_program(line_prog, view, proj);
            glDrawArrays(GL_LINES, surface_vertices, all_vertices - surface_vertices);
        }
        glEnable(GL_DEPTH_TEST);
    }

    void draw_markers(const ViewState& s, int nm, const RenderOptions& o, float scene, const Eigen::Matrix4f& view,
                      const Eigen::Matrix4f& proj) {
        points.clear();
        for (int i = 0; i < nm; ++i) {
            Eigen::Vector3f p = s.markers.row(i).transpose().cast<float>();
            if (!p.allFinite()) continue;
            SampleState st = s.state[static_cast<size_t>(i)];
            auto c = state_color(st);
            float kind = st == SampleState::Occluded ? 1.f : 0.f;
            if (i == o.highlight_marker) points.insert(points.end(), {p.x(), p.y(), p.z(), 1.f, 1.f, 1.f, 2.f});
            points.insert(points.end(), {p.x(), p.y(), p.z(), c[0], c[1], c[2], kind});
        }
        use_program(point_prog, view, proj);
        float radius = o.marker_radius_mm > 0 ? o.marker_radius_mm : 0.012f * scene;
        glUniform1f(glGetUniformLocation(point_prog, "u_radius"), radius);
        glUniform1f(glGetUniformLocation(point_prog, "u_viewport_h"), static_cast<float>(height));
        glEnable(GL_PROGRAM_POINT_SIZE);
        glBindVertexArray(point_vao);
        glBindBuffer(GL_ARRAY_BUFFER, point_vbo);
        glBufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(points.size() * sizeof(float)), points.data(),
                     GL_STREAM_DRAW);
        glDrawArrays(GL_POINTS, 0, static_cast<GLsizei>(points.size() / 7));
    }
};

Renderer::Renderer() : impl_(std::make_unique<Impl>()) {}
double Renderer::last_upload_ms() const { return impl_->upload_ms; }
Renderer::~Renderer() = default;

std::optional<Eigen::Vector2f> Renderer::project(const Eigen::Vector3f& p) const {
    Eigen::Vector4f c = impl_->view_proj * Eigen::Vector4f(p.x(), p.y(), p.z(), 1.f);
    if (c.w() <= 1e-6f) return std::nullopt;
    Eigen::Vector2f ndc(c.x() / c.w(), c.y() / c.w());
    return Eigen::Vector2f((ndc.x() * 0.5f + 0.5f) * static_cast<float>(impl_->width),
                           (1.f - (ndc.y() * 0.5f + 0.5f)) * static_cast<float>(impl_->height));
}

namespace {

void clear_viewport(int width, int height, const RenderOptions& o) {
    glViewport(0, 0, width, height);
    glClearColor(o.background[0], o.background[1], o.background[2], 1.f);
    glClearDepth(1.0);
    glEnable(GL_DEPTH_TEST);
    glDepthFunc(GL_LEQUAL);
    glDisable(GL_BLEND);
    glDisable(GL_CULL_FACE);
    glDisable(GL_SCISSOR_TEST);
    glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
}

}  // namespace

void Renderer::draw(const ViewState& s, const Camera& camera, int width, int height, const RenderOptions& o) {
    Impl& r = *impl_;
    r.width = std::max(width, 1);
    r.height = std::max(height, 1);
    clear_viewport(r.width, r.height, o);

    const Eigen::Matrix4f view = camera.view();
    const Eigen::Matrix4f proj = camera.projection(static_cast<float>(r.width) / static_cast<float>(r.height));
    r.view_proj = proj * view;
    // Mesh space → eye space, composed in double so that a pose a metre away from the
    // origin costs no more float precision than pre-transformed vertices would.
    const Eigen::Matrix4f mesh_view =
        s.mesh_pose ? Eigen::Matrix4f((view.cast<double>() * s.mesh_pose->matrix()).cast<float>()) : view;
    const bool mirrored = s.mesh_pose && s.mesh_pose->linear().determinant() < 0;
    const float scene = std::max(scene_bounds(s).size(), 1.f);

    r.upload_ms = 0;
    if (o.mesh || o.wireframe) {
        const auto t0 = std::chrono::steady_clock::now();
        r.upload_mesh(s);
        r.upload_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
        if (r.mesh_index_count > 0) r.draw_mesh(o, mesh_view, proj, mirrored);
    }

    const int nm = std::min<int>(s.marker_count(), static_cast<int>(s.state.size()));
    r.lines.clear();
    if (o.control_surface && s.surface && !s.surface->empty()) r.add_surface_lines(*s.surface, o.surface_steps);
    const size_t surface_floats = r.lines.size();
    const Eigen::MatrixX3i* control = nullptr;
    if (s.layout && s.layout->triangles.rows() > 0)
        control = &s.layout->triangles;
    else if (s.control_triangles && s.control_triangles->rows() > 0)
        control = s.control_triangles.get();
    if (o.triangulation && control) r.add_control_edges(s, *control, nm);
    if (o.head_axes && s.head_pose) r.add_head_axes(*s.head_pose, 0.18f * scene);
    r.draw_lines(surface_floats, mesh_view, view, proj);

    if (o.markers && nm > 0) r.draw_markers(s, nm, o, scene, view, proj);
    glBindVertexArray(0);
    glUseProgram(0);
}

}  // namespace mofrag::viewer
