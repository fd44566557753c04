#pragma once
#include <Eigen/Core>
#include <array>
#include <optional>
#include <string>
#include <vector>

namespace mofrag {

/// A triangle mesh. Optional arrays are empty when absent.
struct Mesh {
    Eigen::MatrixX3d V;   ///< #vertices × 3 positions (mm unless stated)
    Eigen::MatrixX3i F;   ///< #faces × 3 vertex indices, counter-clockwise seen from outside
    Eigen::MatrixX3d N;   ///< #vertices × 3 unit normals, or empty
    Eigen::MatrixX2d UV;  ///< #vertices × 2 texture coordinates, or empty
    std::vector<std::string> group_names;  ///< names of face groups (OBJ `g`/`o`), or empty
    Eigen::VectorXi face_group;            ///< #faces, index into group_names, or empty
    /// #groups (as group_names) or empty: the diffuse colour (RGB 0..1) of each group's OBJ
    /// material, the `Kd` of its .mtl; std::nullopt where no .mtl gives one.
    std::vector<std::optional<std::array<float, 3>>> group_diffuse;

    int vertex_count() const { return static_cast<int>(V.rows()); }
    int face_count() const { return static_cast<int>(F.rows()); }
};

/// Area-weighted vertex normals of (V, F): #vertices × 3, unit length (zero for isolated vertices).
Eigen::MatrixX3d vertex_normals(const Eigen::MatrixX3d& V, const Eigen::MatrixX3i& F);

/// Empty string if the mesh is usable (finite, ≥ 1 face, indices in range), else the reason.
std::string mesh_problem(const Mesh& mesh);

}  // namespace mofrag
