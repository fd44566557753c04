#pragma once
// Connected components of a triangle mesh: pieces of faces that share vertices.
#include <Eigen/Core>
#include <vector>

namespace mofrag::geometry {

/// Per vertex of `vertex_count`, its component over the faces F (#faces × 3; faces sharing a
/// vertex are connected): labels 0, 1, … in the order of each component's lowest vertex; -1
/// for a vertex no face uses. `count`: the number of components. Faces with an index outside
/// [0, vertex_count) are skipped.
std::vector<int> vertex_components(int vertex_count, const Eigen::MatrixX3i& F, int* count = nullptr);

/// Per face of F, its component: 0 = the component with the most faces, then by decreasing
/// size (equal sizes: as vertex_components orders them); -1 for a face with an index outside
/// [0, vertex_count). `count`: the number of components.
std::vector<int> face_components(int vertex_count, const Eigen::MatrixX3i& F, int* count = nullptr);

}  // namespace mofrag::geometry
