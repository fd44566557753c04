#pragma once
// Who touches whom on a triangle mesh: each vertex's neighbours over edges and the faces
// around it, as compressed rows (one flat array, one start per vertex), sized once.
#include <Eigen/Core>
#include <vector>

namespace mofrag::geometry {

/// Per-vertex lists in one flat array: the items of vertex v are items[start[v]] up to
/// items[start[v + 1]] (exclusive). start has #vertices + 1 entries.
struct VertexLists {
    std::vector<int> start;  ///< #vertices + 1, ascending, start[0] = 0
    std::vector<int> items;  ///< vertex or face indices
    int begin(int v) const noexcept { return start[static_cast<size_t>(v)]; }
    int end(int v) const noexcept { return start[static_cast<size_t>(v) + 1]; }
    int count(int v) const noexcept { return end(v) - begin(v); }
};

/// The neighbours of each of `vertex_count` vertices over the edges of F (#faces × 3 vertex
/// indices), ascending, without repeats. Faces with an index outside [0, vertex_count) are
/// skipped.
VertexLists vertex_adjacency(int vertex_count, const Eigen::MatrixX3i& F);

/// The faces (rows of F) around each of `vertex_count` vertices, ascending; a face appears
/// once per corner it has at the vertex. Faces with an index outside [0, vertex_count) are
/// skipped.
VertexLists vertex_faces(int vertex_count, const Eigen::MatrixX3i& F);

}  // namespace mofrag::geometry
