#pragma once
// A generated face-like test mesh: a spherical cap (radius 120 mm) sampled on a 2 mm grid with a
// mouth slit (no faces between two grid rows for |x| < 24 mm), and a marker layout on it with
// lip_upper / lip_lower rows either side of the slit.
#include <Eigen/Core>
#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "core/marker_frame.h"
#include "core/marker_layout.h"
#include "core/mesh.h"

namespace mofrag::test {

struct SyntheticFace {
    Mesh mesh;
    MarkerLayout layout;
    Positions rest;
    double mouth_y = -20;      ///< slit between the rows at mouth_y and mouth_y − step
    double step = 2;
    double mouth_half_width = 24;
};

inline Eigen::Vector3d cap_point(double x, double y) {
    const double R = 120;
    return {x, y, std::sqrt(R * R - x * x - y * y) - R};
}

inline SyntheticFace synthetic_face() {
    SyntheticFace f;
    const int n = 61;  // −60..60 mm
    const double h = f.step;
    f.mesh.V.resize(n * n, 3);
    auto id = [n](int i, int j) { return j * n + i; };
    for (int j = 0; j < n; ++j)
        for (int i = 0; i < n; ++i) f.mesh.V.row(id(i, j)) = cap_point(-60 + h * i, -60 + h * j).transpose();
    std::vector<Eigen::Vector3i> F;
    const int slit_row = static_cast<int>(std::lround((f.mouth_y - h + 60) / h));  // rows slit_row, slit_row + 1
    for (int j = 0; j + 1 < n; ++j)
        for (int i = 0; i + 1 < n; ++i) {
            const double xc = -60 + h * (i + 0.5);
            if (j == slit_row && std::abs(xc) < f.mouth_half_width) continue;
            F.emplace_back(id(i, j), id(i + 1, j), id(i + 1, j + 1));
            F.emplace_back(id(i, j), id(i + 1, j + 1), id(i, j + 1));
        }
    f.mesh.F.resize(static_cast<Eigen::Index>(F.size()), 3);
    for (size_t k = 0; k < F.size(); ++k) f.mesh.F.row(static_cast<Eigen::Index>(k)) = F[k].transpose();

    std::vector<MarkerInfo> info;
    std::vector<Eigen::Vector3d> pos;
    auto add = [&](const std::string& name, MarkerGroup g, double x, double y) {
        info.push_back({name, g, std::nullopt});
        pos.push_back(cap_point(x, y));
    };
    // Lip rows 3 mm from the slit, corners on the slit line beyond its ends.
    for (int k = 0; k < 6; ++k) {
        const double x = -20 + 8 * k;
        add("ul" + std::to_string(k), MarkerGroup::LipUpper, x, f.mouth_y + 2);
        add("ll" + std::to_string(k), MarkerGroup::LipLower, x, f.mouth_y - h - 2);
    }
    add("mcr", MarkerGroup::Other, -28, f.mouth_y - h / 2);
    add("mcl", MarkerGroup::Other, 28, f.mouth_y - h / 2);
    // A jittered grid elsewhere (deterministic), kept clear of the mouth.
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> jit(-2.5, 2.5);
    int c = 0;
    for (int j = 0; j < 8; ++j)
        for (int i = 0; i < 8; ++i) {
            const double x = -52 + 14.8 * i + jit(rng), y = -52 + 14.8 * j + jit(rng);
            if (std::abs(y - (f.mouth_y - 1)) < 11 && std::abs(x) < 36) continue;
            const MarkerGroup g = y > 25 ? MarkerGroup::Forehead : (y < f.mouth_y ? MarkerGroup::Chin : MarkerGroup::Cheek);
            add("m" + std::to_string(c++), g, x, y);
        }
    f.layout = MarkerLayout(info);
    f.rest.resize(static_cast<Eigen::Index>(pos.size()), 3);
    for (size_t k = 0; k < pos.size(); ++k) f.rest.row(static_cast<Eigen::Index>(k)) = pos[k].transpose();
    return f;
}

/// The synthetic face with a mouth's inside behind the upper lip, as on a scanned head: the
/// lower lip's inside, a flap joined to the lower edge of the slit that curls back and up
/// behind the upper lip (4 rows, 2 mm deeper and 1.5 mm higher each), and the upper teeth, a
/// separate sheet 7 mm behind the upper lip. Both lie closer to the upper lip's control
/// triangles than to any other. `lip_inside` and `teeth` list their vertices.
struct SyntheticMouth {
    SyntheticFace face;
    std::vector<int> lip_inside, teeth;
};

inline SyntheticMouth synthetic_face_with_mouth_inside() {
    SyntheticMouth m;
    m.face = synthetic_face();
    SyntheticFace& f = m.face;
    const double h = f.step, lower_y = f.mouth_y - h;  // the lower edge of the slit
    std::vector<Eigen::Vector3d> V;
    std::vector<Eigen::Vector3i> F;
    const Eigen::Index base = f.mesh.V.rows();
    auto grid = [](int i, int j) { return static_cast<int>(std::lround((i + 60.0) / 2.0)) + 61 * j; };
    const int row = static_cast<int>(std::lround((lower_y + 60) / h));
    std::vector<int> edge, xs;  // the lower edge's vertices inside the slit, and their x
    for (int x = -22; x <= 22; x += 2) edge.push_back(grid(x, row)), xs.push_back(x);
    std::vector<int> prev = edge;
    for (int k = 1; k <= 4; ++k) {
        std::vector<int> cur;
        for (int x : xs) {
            const Eigen::Vector3d p = cap_point(x, lower_y + 1.5 * k) - Eigen::Vector3d(0, 0, 2.0 * k);
            cur.push_back(static_cast<int>(base + static_cast<Eigen::Index>(V.size())));
            m.lip_inside.push_back(cur.back());
            V.push_back(p);
        }
        for (size_t i = 0; i + 1 < cur.size(); ++i) {
            F.emplace_back(prev[i], cur[i + 1], cur[i]);
            F.emplace_back(prev[i], prev[i + 1], cur[i + 1]);
        }
        prev = cur;
    }
    // The upper teeth: a 2 mm grid, x −16..16, 1..9 mm above the slit, 7 mm behind the lip.
    const int t0 = static_cast<int>(base + static_cast<Eigen::Index>(V.size()));
    const int tx = 17, ty = 5;
    for (int j = 0; j < ty; ++j)
        for (int i = 0; i < tx; ++i) {
            m.teeth.push_back(static_cast<int>(base + static_cast<Eigen::Index>(V.size())));
            V.push_back(cap_point(-16 + 2 * i, f.mouth_y + 1 + 2 * j) - Eigen::Vector3d(0, 0, 7));
        }
    for (int j = 0; j + 1 < ty; ++j)
        for (int i = 0; i + 1 < tx; ++i) {
            const int a = t0 + j * tx + i;
            F.emplace_back(a, a + 1, a + tx + 1);
            F.emplace_back(a, a + tx + 1, a + tx);
        }
    f.mesh.V.conservativeResize(base + static_cast<Eigen::Index>(V.size()), 3);
    for (size_t k = 0; k < V.size(); ++k) f.mesh.V.row(base + static_cast<Eigen::Index>(k)) = V[k].transpose();
    const Eigen::Index nf = f.mesh.F.rows();
    f.mesh.F.conservativeResize(nf + static_cast<Eigen::Index>(F.size()), 3);
    for (size_t k = 0; k < F.size(); ++k) f.mesh.F.row(nf + static_cast<Eigen::Index>(k)) = F[k].transpose();
    return m;
}

/// A smooth, non-rigid displacement field (mm) used to move markers in surface tests.
inline Eigen::Vector3d smooth_motion(const Eigen::Vector3d& p) {
    return {3 * std::sin(p.y() / 23.0), 2 * std::cos(p.x() / 17.0), 4 * std::sin((p.x() + p.y()) / 31.0)};
}

}  // namespace mofrag::test
