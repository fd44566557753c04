#pragma once
// The generated face (tests/deform/synthetic_face.h) with separate non-skin components whose
// vertex sets are known by construction: an upper and a lower row of "teeth" behind the mouth
// slit and an eyeball above it, each a closed octahedron.
#include <Eigen/Core>
#include <vector>

#include "tests/deform/synthetic_face.h"

namespace mofrag::test {

struct PartsFace {
    SyntheticFace face;
    std::vector<int> upper_teeth, lower_teeth, eye;  ///< vertex rows, ascending
};

/// Appends an octahedron (radius r mm, centre c, squashed by 0.5 in z) to `mesh` in group
/// `group`; returns its vertex rows.
inline std::vector<int> add_octahedron(Mesh& mesh, const Eigen::Vector3d& c, double r, int group) {
    const int base = mesh.vertex_count();
    Eigen::MatrixX3d V(6, 3);
    V << 1, 0, 0, -1, 0, 0, 0, 1, 0, 0, -1, 0, 0, 0, 0.5, 0, 0, -0.5;
    V *= r;
    V.rowwise() += c.transpose();
    Eigen::MatrixX3i F(8, 3);
    F << 0, 2, 4, 2, 1, 4, 1, 3, 4, 3, 0, 4, 2, 0, 5, 1, 2, 5, 3, 1, 5, 0, 3, 5;
    F.array() += base;
    const auto nv = mesh.V.rows(), nf = mesh.F.rows();
    mesh.V.conservativeResize(nv + 6, 3);
    mesh.V.bottomRows(6) = V;
    mesh.F.conservativeResize(nf + 8, 3);
    mesh.F.bottomRows(8) = F;
    if (group >= 0) {
        mesh.face_group.conservativeResize(nf + 8);
        mesh.face_group.tail(8).setConstant(group);
    }
    std::vector<int> rows;
    for (int k = 0; k < 6; ++k) rows.push_back(base + k);
    return rows;
}

/// With `named`: groups "skin" (the cap), "teeth" (both rows) and "eye_left"; without, no groups.
inline PartsFace parts_face(bool named = true) {
    PartsFace p;
    p.face = synthetic_face();
    Mesh& m = p.face.mesh;
    if (named) {
        m.group_names = {"skin", "teeth", "eye_left"};
        m.face_group = Eigen::VectorXi::Zero(m.F.rows());
    }
    const double y = p.face.mouth_y - p.face.step / 2;  // the slit's centre line
    p.upper_teeth = add_octahedron(m, {0, y + 4, -12}, 6, named ? 1 : -1);
    p.lower_teeth = add_octahedron(m, {0, y - 5, -13}, 6, named ? 1 : -1);
    p.eye = add_octahedron(m, {-30, 25, -15}, 10, named ? 2 : -1);
    return p;
}

}  // namespace mofrag::test
