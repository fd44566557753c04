#include "deform/triangulation.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <map>
#include <opencv2/imgproc.hpp>
#include <set>

#include "core/error.h"

namespace mofrag::deform {

namespace {

std::string marker_label(const MarkerLayout& layout, int i) {
    if (i >= 0 && i < layout.size() && !layout[i].name.empty()) return layout[i].name;
    std::string s = "#";  // appended, not operator+: GCC 12 warns falsely (-Wrestrict) on "#" + string
    s += std::to_string(i);
    return s;
}

std::string triangle_label(const MarkerLayout& layout, const Eigen::Vector3i& t) {
    std::string s = "(";
    s += marker_label(layout, t[0]);
    s += ", ";
    s += marker_label(layout, t[1]);
    s += ", ";
    s += marker_label(layout, t[2]);
    s += ")";
    return s;
}

double signed_area(const Eigen::MatrixX2d& D, const Eigen::Vector3i& t) {
    const Eigen::Vector2d a = D.row(t[0]), b = D.row(t[1]), c = D.row(t[2]);
    return 0.5 * ((b - a).x() * (c - a).y() - (b - a).y() * (c - a).x());
}

bool across_mouth(const MarkerLayout& layout, const Eigen::Vector3i& t) {
    bool up = false, low = false;
    for (int k = 0; k < 3; ++k) {
        if (t[k] < 0 || t[k] >= layout.size()) continue;
        up |= layout[t[k]].group == MarkerGroup::LipUpper;
        low |= layout[t[k]].group == MarkerGroup::LipLower;
    }
    return up && low;
}

double min_angle_deg(const Eigen::MatrixX2d& D, const Eigen::Vector3i& t) {
    double m = 180;
    for (int k = 0; k < 3; ++k) {
        const Eigen::Vector2d a = D.row(t[k]), b = D.row(t[(k + 1) % 3]), c = D.row(t[(k + 2) % 3]);
        const Eigen::Vector2d u = b - a, v = c - a;
        const double den = u.norm() * v.norm();
        if (den <= 0) return 0;
        m = std::min(m, std::acos(std::clamp(u.dot(v) / den, -1.0, 1.0)) * 180.0 / M_PI);
    }
    return m;
}

std::map<std::pair<int, int>, int> edge_counts(const std::vector<Eigen::Vector3i>& tris) {
    std::map<std::pair<int, int>, int> c;
    for (const auto& t : tris)
        for (int k = 0; k < 3; ++k) {
            int a = t[k], b = t[(k + 1) % 3];
            if (a > b) std::swap(a, b);
            ++c[{a, b}];
        }
    return c;
}

}  // namespace

bool TriangulationOptions::valid(std::string* why) const {
    auto fail = [&](const char* m) { if (why) *why = m; return false; };
    if (!(sliver_angle_deg >= 0 && sliver_angle_deg < 60)) return fail("sliver_angle_deg must be in [0, 60)");
    if (!(long_edge_factor >= 0)) return fail("long_edge_factor must be >= 0");
    return true;
}

Eigen::MatrixX2d face_parameterization(const Positions& rest, const std::optional<Eigen::Vector3d>& outward) {
    const Eigen::Index n = rest.rows();
    if (n < 3) throw Error("need at least 3 markers for a control surface, got " + std::to_string(n));
    for (Eigen::Index i = 0; i < n; ++i)
        if (!rest.row(i).allFinite())
            throw Error("rest marker " + std::to_string(i) + " has a non-finite position");
    const Eigen::RowVector3d c = rest.colwise().mean();
    const Eigen::MatrixX3d X = rest.rowwise() - c;
    const Eigen::Matrix3d C = X.transpose() * X / static_cast<double>(n);
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(C);
    const Eigen::Vector3d ev = es.eigenvalues();  // ascending
    const double big = std::sqrt(std::max(ev[2], 0.0));
    const double mid = std::sqrt(std::max(ev[1], 0.0));
    if (!(big > 0) || mid < 1e-6 * big)
        throw Error("markers are collinear (spread " + std::to_string(mid) + " mm across the line of " +
                    std::to_string(big) + " mm): no surface can be built");
    Eigen::Vector3d a = es.eigenvectors().col(2), b = es.eigenvectors().col(1);
    if (outward && a.cross(b).dot(*outward) < 0) b = -b;
    Eigen::MatrixX2d D(n, 2);
    D.col(0) = X * a;
    D.col(1) = X * b;
    return D;
}

std::vector<std::vector<int>> marker_neighbours(const Eigen::MatrixX3i& T, int marker_count) {
    std::vector<std::vector<int>> nb(static_cast<size_t>(marker_count));
    for (Eigen::Index t = 0; t < T.rows(); ++t)
        for (int k = 0; k < 3; ++k)
            for (int l = 0; l < 3; ++l)
                if (k != l) nb[static_cast<size_t>(T(t, k))].push_back(T(t, l));
    for (auto& v : nb) {
        std::sort(v.begin(), v.end());
        v.erase(std::unique(v.begin(), v.end()), v.end());
    }
    return nb;
}

Eigen::MatrixX3i triangle_adjacency(const Eigen::MatrixX3i& T) {
    Eigen::MatrixX3i A = Eigen::MatrixX3i::Constant(T.rows(), 3, -1);
    std::map<std::pair<int, int>, std::pair<int, int>> first;  // edge -> (triangle, slot)
    for (Eigen::Index t = 0; t < T.rows(); ++t)
        for (int e = 0; e < 3; ++e) {
            int a = T(t, (e + 1) % 3), b = T(t, (e + 2) % 3);
            if (a > b) std::swap(a, b);
            auto it = first.find({a, b});
            if (it == first.end()) {
                first[{a, b}] = {static_cast<int>(t), e};
            } else {
                A(t, e) = it->second.first;
                A(it->second.first, it->second.second) = static_cast<int>(t);
            }
        }
    return A;
}

std::string triangulation_problem(const ControlTriangulation& tri, const MarkerLayout& layout,
                                  const Positions& rest) {
    const Eigen::MatrixX3i& T = tri.triangles;
    const int n = static_cast<int>(rest.rows());
    if (T.rows() == 0) return "control triangulation has no triangles";
    if (tri.domain.rows() != n) return "control domain has a different marker count";
    std::vector<Eigen::Vector3i> tris;
    double scale = 0;
    for (int i = 0; i < n; ++i) scale = std::max(scale, tri.domain.row(i).norm());
    for (Eigen::Index t = 0; t < T.rows(); ++t) {
        const Eigen::Vector3i f = T.row(t).transpose();
        for (int k = 0; k < 3; ++k)
            if (f[k] < 0 || f[k] >= n)
                return "control triangle " + std::to_string(t) + " refers to marker " + std::to_string(f[k]) +
                       " outside 0.." + std::to_string(n - 1);
        if (f[0] == f[1] || f[1] == f[2] || f[0] == f[2])
            return "control triangle " + triangle_label(layout, f) + " repeats a marker";
        if (across_mouth(layout, f))
            return "control triangle " + triangle_label(layout, f) +
                   " spans the mouth (holds both lip_upper and lip_lower markers)";
        const Eigen::Vector3d a = rest.row(f[0]), b = rest.row(f[1]), c = rest.row(f[2]);
        const double area3 = 0.5 * (b - a).cross(c - a).norm();
        const double longest = std::max({(b - a).norm(), (c - b).norm(), (a - c).norm()});
        if (!(area3 > 1e-6 * longest * longest))
            return "control triangle " + triangle_label(layout, f) + " is degenerate (its markers are collinear)";
        const double area2 = signed_area(tri.domain, f);
        if (std::abs(area2) <= 1e-9 * scale * scale)
            return "control triangle " + triangle_label(layout, f) + " is degenerate in the face parameterisation";
        if (area2 < 0)
            return "control triangle " + triangle_label(layout, f) +
                   " is folded (reversed relative to the other triangles in the face parameterisation)";
        tris.push_back(f);
    }
    for (const auto& [e, count] : edge_counts(tris))
        if (count > 2)
            return "control edge (" + marker_label(layout, e.first) + ", " + marker_label(layout, e.second) +
                   ") is shared by " + std::to_string(count) + " triangles (at most 2 allowed)";
    return {};
}

ControlTriangulation control_triangulation(const MarkerLayout& layout, const Positions& rest,
                                           const TriangulationOptions& options,
                                           const std::optional<Eigen::Vector3d>& outward) {
    std::string why;
    if (!options.valid(&why)) throw Error("triangulation options: " + why);
    if (layout.size() != rest.rows())
        throw Error("layout has " + std::to_string(layout.size()) + " markers but " +
                    std::to_string(rest.rows()) + " rest positions were given");
    ControlTriangulation out;
    out.domain = face_parameterization(rest, outward);
    const int n = static_cast<int>(rest.rows());

    if (layout.triangles.rows() > 0) {
        out.triangles = layout.triangles;
        // Orientation: the layout fixes a consistent winding; if it disagrees with the domain
        // everywhere, flip the winding; a mixture means folds, reported below.
        int neg = 0;
        for (Eigen::Index t = 0; t < out.triangles.rows(); ++t) {
            const Eigen::Vector3i f = out.triangles.row(t).transpose();
            if ((f.array() < 0).any() || (f.array() >= n).any()) continue;
            if (signed_area(out.domain, f) < 0) ++neg;
        }
        if (2 * neg > out.triangles.rows()) out.triangles.col(1).swap(out.triangles.col(2));
        const std::string p = triangulation_problem(out, layout, rest);
        if (!p.empty()) throw Error(p);
        return out;
    }

    // Delaunay of the parameterised markers.
    Eigen::Vector2d lo = out.domain.colwise().minCoeff(), hi = out.domain.colwise().maxCoeff();
    const double pad = 0.1 * (hi - lo).norm() + 1;
    cv::Subdiv2D sub(cv::Rect2f(static_cast<float>(lo.x() - pad), static_cast<float>(lo.y() - pad),
                                static_cast<float>(hi.x() - lo.x() + 2 * pad),
                                static_cast<float>(hi.y() - lo.y() + 2 * pad)));
    std::map<std::pair<float, float>, int> by_point;
    for (int i = 0; i < n; ++i) {
        const cv::Point2f p(static_cast<float>(out.domain(i, 0)), static_cast<float>(out.domain(i, 1)));
        auto [it, fresh] = by_point.insert({{p.x, p.y}, i});
        if (!fresh)
            throw Error("markers " + marker_label(layout, it->second) + " and " + marker_label(layout, i) +
                        " coincide in the face parameterisation");
        sub.insert(p);
    }
    std::vector<cv::Vec6f> list;
    sub.getTriangleList(list);
    std::vector<Eigen::Vector3i> tris;
    for (const auto& v : list) {
        Eigen::Vector3i f;
        bool ok = true;
        for (int k = 0; k < 3; ++k) {
            auto it = by_point.find({v[2 * k], v[2 * k + 1]});
            if (it == by_point.end()) { ok = false; break; }
            f[k] = it->second;
        }
        if (!ok || across_mouth(layout, f)) continue;
        if (signed_area(out.domain, f) < 0) std::swap(f[1], f[2]);
        if (signed_area(out.domain, f) <= 0) continue;
        tris.push_back(f);
    }
    // Peel boundary slivers and long hull edges (they bridge concavities such as the eyes).
    std::vector<double> lengths;
    for (const auto& f : tris)
        for (int k = 0; k < 3; ++k) lengths.push_back((rest.row(f[k]) - rest.row(f[(k + 1) % 3])).norm());
    double median = 0;
    if (!lengths.empty()) {
        std::nth_element(lengths.begin(), lengths.begin() + static_cast<long>(lengths.size() / 2), lengths.end());
        median = lengths[lengths.size() / 2];
    }
    for (bool changed = true; changed && !tris.empty();) {
        changed = false;
        auto counts = edge_counts(tris);
        std::vector<Eigen::Vector3i> keep;
        for (const auto& f : tris) {
            bool boundary = false;
            double longest_boundary = 0;
            for (int k = 0; k < 3; ++k) {
                int a = f[k], b = f[(k + 1) % 3];
                if (a > b) std::swap(a, b);
                if (counts[{a, b}] == 1) {
                    boundary = true;
                    longest_boundary = std::max(longest_boundary, (rest.row(a) - rest.row(b)).norm());
                }
            }
            const bool sliver = boundary && min_angle_deg(out.domain, f) < options.sliver_angle_deg;
            const bool too_long = boundary && options.long_edge_factor > 0 &&
                                  longest_boundary > options.long_edge_factor * median;
            if (sliver || too_long) {
                changed = true;
                continue;
            }
            keep.push_back(f);
        }
        if (keep.empty()) break;
        tris.swap(keep);
    }
    out.triangles.resize(static_cast<Eigen::Index>(tris.size()), 3);
    for (size_t t = 0; t < tris.size(); ++t) out.triangles.row(static_cast<Eigen::Index>(t)) = tris[t].transpose();
    const std::string p = triangulation_problem(out, layout, rest);
    if (!p.empty()) throw Error(p);
    return out;
}

}  // namespace mofrag::deform
