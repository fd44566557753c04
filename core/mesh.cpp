#include "core/mesh.h"

#include <Eigen/Geometry>

namespace mofrag {

Eigen::MatrixX3d vertex_normals(const Eigen::MatrixX3d& V, const Eigen::MatrixX3i& F) {
    Eigen::MatrixX3d N = Eigen::MatrixX3d::Zero(V.rows(), 3);
    for (Eigen::Index f = 0; f < F.rows(); ++f) {
        const Eigen::Vector3d a = V.row(F(f, 0)), b = V.row(F(f, 1)), c = V.row(F(f, 2));
        const Eigen::Vector3d n = (b - a).cross(c - a);  // length = 2 × area: area weighting
        for (int k = 0; k < 3; ++k) N.row(F(f, k)) += n.transpose();
    }
    for (Eigen::Index i = 0; i < N.rows(); ++i) {
        const double l = N.row(i).norm();
        if (l > 0) N.row(i) /= l;
    }
    return N;
}

std::string mesh_problem(const Mesh& mesh) {
    if (mesh.V.rows() == 0) return "mesh has no vertices";
    if (mesh.F.rows() == 0) return "mesh has no faces";
    if (!mesh.V.allFinite()) {
        for (Eigen::Index i = 0; i < mesh.V.rows(); ++i)
            if (!mesh.V.row(i).allFinite())
                return "vertex " + std::to_string(i) + " has a non-finite coordinate";
    }
    if (mesh.F.minCoeff() < 0 || mesh.F.maxCoeff() >= mesh.V.rows())
        return "a face refers to a vertex outside 0.." + std::to_string(mesh.V.rows() - 1);
    return {};
}

}  // namespace mofrag
