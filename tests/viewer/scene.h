#pragma once
// Generated test scenes for the viewer tests: an ellipsoidal "head" mesh with markers on
// its front surface, one marker in each sample state.
#include <Eigen/Core>
#include <cmath>
#include <memory>

#include "viewer/view_state.h"

namespace mofrag::test {

/// Ellipsoid with semi-axes (a, b, c) mm centred at the origin, `rings` × `segments` quads.
inline Mesh ellipsoid_mesh(double a, double b, double c, int rings, int segments) {
    Mesh m;
    m.V.resize((rings + 1) * segments, 3);
    for (int i = 0; i <= rings; ++i) {
        double th = M_PI * i / rings;
        for (int j = 0; j < segments; ++j) {
            double ph = 2 * M_PI * j / segments;
            m.V.row(i * segments + j) << a * std::sin(th) * std::sin(ph), b * std::cos(th), c * std::sin(th) * std::cos(ph);
        }
    }
    m.F.resize(rings * segments * 2, 3);
    int f = 0;
    for (int i = 0; i < rings; ++i)
        for (int j = 0; j < segments; ++j) {
            int p = i * segments + j, q = i * segments + (j + 1) % segments;
            int r = p + segments, s = q + segments;
            m.F.row(f++) << p, r, q;
            m.F.row(f++) << q, r, s;
        }
    return m;
}

/// A 5 × 4 grid of markers on the front (+z) of the ellipsoid, a triangulation over the
/// grid, and states cycling through all five SampleStates (marker 7 occluded).
inline viewer::ViewState ellipsoid_scene(double a = 75, double b = 100, double c = 70) {
    viewer::ViewState s;
    s.mesh = std::make_shared<Mesh>(ellipsoid_mesh(a, b, c, 48, 64));
    const int cols = 5, rows = 4;
    std::vector<MarkerInfo> infos;
    s.markers.resize(cols * rows, 3);
    for (int r = 0; r < rows; ++r)
        for (int k = 0; k < cols; ++k) {
            double th = M_PI * (0.3 + 0.4 * r / (rows - 1)), ph = -0.8 + 1.6 * k / (cols - 1);
            s.markers.row(r * cols + k) << a * std::sin(th) * std::sin(ph), b * std::cos(th),
                c * std::sin(th) * std::cos(ph);
            MarkerInfo info;
            info.name = std::to_string(r * cols + k);
            info.name.insert(0, 1, 'm');  // (operator+ here trips a GCC 12 -Wrestrict false positive)
            info.group = MarkerGroup::Cheek;
            infos.push_back(info);
        }
    auto layout = std::make_shared<MarkerLayout>(infos);
    layout->triangles.resize((rows - 1) * (cols - 1) * 2, 3);
    int t = 0;
    for (int r = 0; r + 1 < rows; ++r)
        for (int k = 0; k + 1 < cols; ++k) {
            int p = r * cols + k;
            layout->triangles.row(t++) << p, p + cols, p + 1;
            layout->triangles.row(t++) << p + 1, p + cols, p + cols + 1;
        }
    s.layout = layout;
    const SampleState cycle[] = {SampleState::Measured, SampleState::Predicted, SampleState::Filled,
                                 SampleState::Rejected, SampleState::Measured};
    for (int i = 0; i < cols * rows; ++i) s.state.push_back(cycle[i % 5]);
    s.state[7] = SampleState::Occluded;
    s.head_pose = Eigen::Isometry3d::Identity();
    return s;
}

}  // namespace mofrag::test
