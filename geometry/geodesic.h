#pragma once
// Distances along a mesh's surface.
#include <Eigen/Core>
#include <vector>

namespace mofrag::geometry {

/// Shortest distances (mesh units, e.g. mm) from the vertices `sources` to every vertex of
/// (V, F) along mesh edges (Dijkstra): V #vertices × 3, F #faces × 3. Only edges whose two
/// ends are `allowed` (one flag per vertex; empty = every vertex) are walked. Infinity for a
/// vertex not reached; sources that are not allowed or out of range are ignored.
std::vector<double> geodesic_distances(const Eigen::MatrixX3d& V, const Eigen::MatrixX3i& F,
                                       const std::vector<int>& sources, const std::vector<char>& allowed = {});

}  // namespace mofrag::geometry
