#include "bind/bind.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>

#include "bind/detail/stages.h"
#include "core/error.h"

namespace mofrag::bind {

namespace detail {

std::string fmt(const char* f, double a, double b, double c) {
    char buf[256];
    std::snprintf(buf, sizeof buf, f, a, b, c);
    return buf;
}

double median(std::vector<double> v) {
    if (v.empty()) return 0;
    const auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
    std::nth_element(v.begin(), mid, v.end());
    return *mid;
}

// Rows of `take` frame k, in `rows` order, as #rows × 3.
Positions rows_of(const MarkerFrame& f, const std::vector<int>& rows) {
    Positions P(static_cast<Eigen::Index>(rows.size()), 3);
    for (size_t i = 0; i < rows.size(); ++i) P.row(static_cast<Eigen::Index>(i)) = f.P.row(rows[i]);
    return P;
}

bool all_valid(const MarkerFrame& f, const std::vector<int>& rows) {
    for (int r : rows)
        if (!f.valid(r) || !f.P.row(r).allFinite()) return false;
    return true;
}

// Frames spread evenly over the take, at most `n`.
std::vector<size_t> sample_frames(size_t count, size_t n) {
    std::vector<size_t> out;
    const size_t step = std::max<size_t>(1, count / std::max<size_t>(1, n));
    for (size_t k = 0; k < count; k += step) out.push_back(k);
    return out;
}

// Mean distance from each mirrored point to its nearest original point: 0 for a cloud
// symmetric about the plane through c with unit normal n.
double mirror_score(const Positions& P, const Eigen::Vector3d& c, const Eigen::Vector3d& n) {
    double sum = 0;
    for (Eigen::Index i = 0; i < P.rows(); ++i) {
        const Eigen::Vector3d p = P.row(i).transpose();
        const Eigen::Vector3d m = p - 2 * (p - c).dot(n) * n;
        sum += std::sqrt((P.rowwise() - m.transpose()).rowwise().squaredNorm().minCoeff());
    }
    return sum / static_cast<double>(std::max<Eigen::Index>(1, P.rows()));
}

char axis_name(int a) { return static_cast<char>('x' + a); }

Eigen::Vector3d box_centre(const Eigen::MatrixX3d& V) {
    const Eigen::Vector3d lo = V.colwise().minCoeff(), hi = V.colwise().maxCoeff();
    return 0.5 * (lo + hi);
}

}  // namespace detail

using namespace detail;

bool BindOptions::valid(std::string* why) const {
    auto fail = [&](const std::string& w) {
        if (why) *why = w;
        return false;
    };
    if (up_axis != 0 && up_axis != 'x' && up_axis != 'y' && up_axis != 'z') return fail("--up-axis must be auto, x, y or z");
    if (mesh_units_mm < 0 || !std::isfinite(mesh_units_mm)) return fail("--units must be auto, mm, cm or m");
    if (neutral_frame && *neutral_frame < 0) return fail("--neutral-frame must be >= 0");
    if (!(jig_tolerance_mm > 0)) return fail("the jig tolerance must be > 0 mm");
    if (!(flag_mm > 0)) return fail("the flag threshold must be > 0 mm");
    if (!(band_margin >= 1)) return fail("the head band margin must be >= 1");
    return true;
}

std::map<std::string, int> read_landmarks(const std::filesystem::path& path) {
    std::ifstream in(path);
    if (!in) throw IoError(path, "cannot open (a landmarks JSON {\"MARKER\": VERTEX, …})");
    nlohmann::json j;
    try {
        j = nlohmann::json::parse(in);
    } catch (const nlohmann::json::exception& e) {
        throw FormatError(path, std::string("not JSON: ") + e.what());
    }
    if (!j.is_object()) throw FormatError(path, "expected an object {\"MARKER\": VERTEX, …}");
    std::map<std::string, int> out;
    for (auto it = j.begin(); it != j.end(); ++it) {
        if (!it.value().is_number_integer() || it.value().get<long long>() < 0)
            throw FormatError(path, "marker " + it.key() + ": expected a vertex index >= 0");
        out[it.key()] = static_cast<int>(it.value().get<long long>());
    }
    return out;
}

BindResult bind_take(const Mesh& mesh_in, const std::filesystem::path& mesh_path, const Take& take,
                     const std::string& take_name, const BindOptions& o,
                     const std::function<void(const std::string&)>& progress) {
    const std::function<void(const std::string&)> say = [&](const std::string& s) {
        if (progress) progress(s);
    };
    std::string why;
    if (!o.valid(&why)) throw UsageError(why);
    if (const std::string mp = mesh_problem(mesh_in); !mp.empty()) throw FormatError(mesh_path, mp);
    if (take.frames.empty()) throw FormatError(take_name, "take has no frames");
    BindResult r;
    Binding& b = r.binding;
    b.mesh = mesh_path;
    b.take = take_name;
    b.flag_threshold_mm = o.flag_mm;

    // Mesh in mm.
    if (o.mesh_units_mm > 0) {
        b.mesh_units_mm = o.mesh_units_mm;
        r.units_note = fmt("%g mm per unit (given)", o.mesh_units_mm);
    } else {
        b.mesh_units_mm = auto_mesh_units_mm(mesh_in, &r.units_note);
    }
    Mesh mesh = mesh_in;
    mesh.V *= b.mesh_units_mm;
    const Eigen::Vector3d centre = box_centre(mesh.V);
    const int lr_axis = symmetry_axis(mesh.V);
    say("bind: mesh " + mesh_path.filename().string() + ": " + std::to_string(mesh.vertex_count()) + " vertices, " +
        r.units_note + ", symmetric about " + std::string(1, axis_name(lr_axis)));

    MarkerSets ms = marker_sets(take, take_name, o, r, say);
    const NeutralFace neutral = neutral_face(take, take_name, o, ms, r, say);
    b.neutral_frame = neutral.frame;
    const MarkerFrame& nf = neutral.frames_averaged > 0 ? neutral.averaged : take.frames[static_cast<size_t>(neutral.frame)];

    const FitOutcome fit = fit_to_mesh(mesh, mesh_path, lr_axis, take, take_name, o, nf, neutral.frame, ms, r, say);
    r.best_score_mm = fit.best.score;
    b.take_to_mesh = fit.best.T;
    bind_to_surface(take, nf, ms, fit, b);
    flag_markers(o.flag_mm, r);
    face_axes(mesh, lr_axis, fit.best.T, o, r);
    face_landmarks(mesh, *fit.surface, centre, r);
    marker_groups(centre, r);
    return r;
}

}  // namespace mofrag::bind
