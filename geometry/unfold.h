#pragma once
// Skin that folds over: triangles of a deformed mesh turned over from their rest orientation
// are unfolded by relaxing the displacement around them. Each frame every triangle with a
// corner that may move is checked against its rest normal (turned with the mesh); where any
// has turned over (dot < 0), the movable vertices of those triangles and two rings round them
// are relaxed: their displacement from rest moves towards the mean of their neighbours'
// (Gauss–Seidel steps with over-relaxation, the region's rim held), until no triangle there
// is turned over (checked every 10 steps, at most 100; the region grows by a ring after 30
// steps without success), each connected piece of the region on its own; a piece whose worst
// triangle has barely turned is relaxed in proportion (smoothstep of −cos of the turn up to
// 0.5), so the mesh does not jump when a triangle tips past edge-on.
#include <Eigen/Core>
#include <vector>

#include "geometry/adjacency.h"

namespace mofrag::geometry {

/// The unfolding of one mesh: set up once, then unfold() each frame without allocating.
class Unfolder {
public:
    Unfolder() = default;
    /// rest: the mesh at rest, #vertices × 3 (mm); F: #faces × 3; both held by reference and
    /// must outlive the unfolder. movable: per vertex, 1 where unfolding may move it.
    Unfolder(const Eigen::MatrixX3d& rest, const Eigen::MatrixX3i& F, std::vector<char> movable);
    /// Unfolds V (#vertices × 3, the deformed mesh, same space as rest up to `rotation`, the
    /// mesh's rotation from rest) in place. Never throws, never allocates.
    void unfold(Eigen::MatrixX3d& V, const Eigen::Matrix3d& rotation) noexcept;
    /// Triangles turned over in the last unfold() before / after it.
    int folded_before() const { return folded_before_; }
    int folded_after() const { return folded_after_; }

private:
    const Eigen::MatrixX3d* rest_ = nullptr;
    const Eigen::MatrixX3i* F_ = nullptr;
    Eigen::MatrixX3d* V_ = nullptr;            // the mesh being unfolded, during unfold()
    Eigen::Matrix3d rot_ = Eigen::Matrix3d::Identity();
    Eigen::MatrixX3d rest_normals_;            // per triangle, unnormalised
    VertexLists adj_;                          // vertex → neighbouring vertices
    VertexLists tris_;                         // vertex → its triangles
    std::vector<char> movable_;
    std::vector<int> check_tris_;              // triangles with a corner that may move
    std::vector<char> in_region_;              // per vertex, this frame
    std::vector<int> region_, piece_;
    std::vector<char> taken_;                  // per vertex: in a piece already
    Eigen::MatrixX3d V_before_;                // the mesh before unfolding, this frame
    int folded_before_ = 0, folded_after_ = 0;
    bool turned(int t) const noexcept;
    double turn_depth(int t) const noexcept;
    int count_turned(const std::vector<int>& vertices) const noexcept;
    void grow(std::vector<int>& vertices) noexcept;
    int relax(std::vector<int>& vertices) noexcept;
    void finish() noexcept;
};

}  // namespace mofrag::geometry
