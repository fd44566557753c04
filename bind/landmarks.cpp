#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <utility>

#include "bind/detail/stages.h"

namespace mofrag::bind::detail {

void face_landmarks(const Mesh& mesh_mm, const SurfaceIndex& surface, const Eigen::Vector3d& centre, BindResult& r) {
    const Eigen::MatrixX3d& V = mesh_mm.V;
    const Binding& b = r.binding;
    FaceLandmarks& L = r.landmarks;
    const Eigen::Vector3d lat = L.lateral, up = L.up, fwd = L.forward;
    Eigen::Vector3d face_c = Eigen::Vector3d::Zero();
    for (const BoundMarker& bm : b.markers) face_c += bm.surface;
    face_c /= static_cast<double>(b.markers.size());
    // Landmarks from the skin component's profile: the nose tip is the most forward point
    // near the symmetry plane within the markers' height; the mouth line is the deepest
    // point of the profile between the two lips below it; the eyes are the deepest points
    // of the face ±32 mm from the plane, above the nose tip.
    const double cl = centre.dot(lat);
    double umin = INFINITY, umax = -INFINITY;
    for (const BoundMarker& bm : b.markers) {
        umin = std::min(umin, bm.surface.dot(up));
        umax = std::max(umax, bm.surface.dot(up));
    }
    const std::vector<int>& sv = surface.vertices();
    auto profile = [&](double x0, double x1, double u0, double u1, double bin) {
        const int nb = std::max(1, static_cast<int>(std::ceil((u1 - u0) / bin)));
        std::vector<double> g(static_cast<size_t>(nb), -INFINITY);
        std::vector<int> gv(static_cast<size_t>(nb), -1);
        for (int v : sv) {
            const Eigen::Vector3d p = V.row(v).transpose();
            const double x = std::abs(p.dot(lat) - cl), u = p.dot(up);
            if (x < x0 || x > x1 || u < u0 || u >= u1) continue;
            const int k = std::min(nb - 1, static_cast<int>((u - u0) / bin));
            if (p.dot(fwd) > g[static_cast<size_t>(k)]) {
                g[static_cast<size_t>(k)] = p.dot(fwd);
                gv[static_cast<size_t>(k)] = v;
            }
        }
        return std::pair{g, gv};
    };
    {
        auto [g, gv] = profile(0, 5, umin - 10, umax + 10, 1.0);
        size_t k = static_cast<size_t>(std::max_element(g.begin(), g.end()) - g.begin());
        L.nose_tip = gv[k] >= 0 ? Eigen::Vector3d(V.row(gv[k]).transpose()) : face_c;
    }
    const double un = L.nose_tip.dot(up);
    {
        const double u0 = un - 60, u1 = un - 12;
        auto [g, gv] = profile(0, 4, u0, u1, 1.0);
        // Lips: the most forward bins of the upper and lower halves; the mouth line: the
        // deepest bin between them.
        int hi_k = -1, lo_k = -1;
        const int nb = static_cast<int>(g.size());
        for (int k = 0; k < nb; ++k) {
            if (!std::isfinite(g[static_cast<size_t>(k)])) continue;
            const double u = u0 + k + 0.5;
            if (u > un - 32) {
                if (hi_k < 0 || g[static_cast<size_t>(k)] > g[static_cast<size_t>(hi_k)]) hi_k = k;
            } else if (lo_k < 0 || g[static_cast<size_t>(k)] > g[static_cast<size_t>(lo_k)]) {
                lo_k = k;
            }
        }
        double um = un - 30;
        if (hi_k >= 0 && lo_k >= 0) {
            int mk = -1;
            for (int k = lo_k; k <= hi_k; ++k)
                if (std::isfinite(g[static_cast<size_t>(k)]) &&
                    (mk < 0 || g[static_cast<size_t>(k)] < g[static_cast<size_t>(mk)]))
                    mk = k;
            if (mk >= 0 && mk != lo_k && mk != hi_k) um = u0 + mk + 0.5;
        }
        L.mouth = L.nose_tip + (um - un) * up - 8 * fwd;
    }
    const double um = L.mouth.dot(up);
    const double D = std::max(15.0, un - um);  // nose tip to mouth line, mm
    {
        // Eyes: the deepest bin of the face 22–42 mm from the plane, between half and 1.1 ×
        // D above the nose tip (ICT: 0.8 D); else 0.8 D.
        auto [g, gv] = profile(22, 42, un + 0.5 * D, un + 1.1 * D, 2.0);
        int k = -1;
        for (int i = 1; i + 1 < static_cast<int>(g.size()); ++i)
            if (std::isfinite(g[static_cast<size_t>(i)]) && (k < 0 || g[static_cast<size_t>(i)] < g[static_cast<size_t>(k)]))
                k = i;
        const double ue = k >= 0 ? un + 0.5 * D + 2.0 * k + 1.0 : un + 0.8 * D;
        L.eye_l = L.nose_tip + (ue - un) * up + 32 * lat - 20 * fwd;
        L.eye_r = L.nose_tip + (ue - un) * up - 32 * lat - 20 * fwd;
    }
    const double ue = L.eye_l.dot(up);

    r.landmarks_note = fmt("nose tip %.0f mm above the mouth line, eyes %.0f mm above the nose tip", D, ue - un);
}

void marker_groups(const Eigen::Vector3d& centre, BindResult& r) {
    const FaceLandmarks& L = r.landmarks;
    const Eigen::Vector3d lat = L.lateral, up = L.up;
    const double cl = centre.dot(lat);
    const double un = L.nose_tip.dot(up);
    const double um = L.mouth.dot(up);
    const double D = std::max(15.0, un - um);  // nose tip to mouth line, mm
    const double ue = L.eye_l.dot(up);
    // Groups from the place on the face (D: nose tip to mouth line, about 30 mm).
    // Proportions from the ICT face (D = 37.7 mm there): eyes 0.8 D above the nose tip,
    // brows 0.75 D above the eyes, mouth corners 0.67 D out, chin 1.1 D below the mouth.
    for (BoundMarker& bm : r.binding.markers) {
        const Eigen::Vector3d p = bm.surface;
        const double x = std::abs(p.dot(lat) - cl), u = p.dot(up);
        MarkerGroup g = MarkerGroup::Cheek;
        if (std::abs(u - um) < 0.4 * D && x < 0.75 * D) {
            g = (x > 0.55 * D && std::abs(u - um) < 0.2 * D) ? MarkerGroup::Other
                : u >= um                                  ? MarkerGroup::LipUpper
                                                           : MarkerGroup::LipLower;
        } else if (u < um - 0.4 * D) {
            g = x < 0.8 * D ? MarkerGroup::Chin : MarkerGroup::Jaw;
        } else if (u < um && x > 1.3 * D) {
            g = MarkerGroup::Jaw;
        } else if (u > ue + 1.1 * D) {
            g = MarkerGroup::Forehead;
        } else if (u > ue + 0.35 * D) {
            g = MarkerGroup::Brow;
        } else if (x < 0.55 * D && u > un - 0.4 * D && u < ue) {
            g = MarkerGroup::Nose;
        } else if (x < 0.35 * D && u >= ue) {
            g = MarkerGroup::Nose;  // the bridge, between the eyes
        }
        bm.group = g;
    }
}

}  // namespace mofrag::bind::detail
