#pragma once
// Closest points on a triangle mesh (a subset of its faces).
#include <Eigen/Core>
#include <vector>

namespace mofrag::geometry {

/// The point of triangle (a, b, c) closest to p (a degenerate triangle: its first corner).
Eigen::Vector3d closest_on_triangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                                    const Eigen::Vector3d& c);

/// Closest-point queries against the faces `faces` of (V, F) (mesh space, mm); V and F are
/// held by reference and must outlive the index.
class SurfaceIndex {
public:
    /// faces: indices into F; empty = every face.
    SurfaceIndex(const Eigen::MatrixX3d& V, const Eigen::MatrixX3i& F, const std::vector<int>& faces = {});
    struct Hit {
        Eigen::Vector3d point = Eigen::Vector3d::Zero();  ///< closest surface point
        int face = -1;                                    ///< index into F
        int vertex = -1;                                  ///< used vertex nearest to `point`
        double distance = 0;                              ///< |query − point|, mm
    };
    /// The closest point to p among the faces around the used vertices nearest to p.
    Hit closest(const Eigen::Vector3d& p) const;
    /// The vertices the faces use, in the order the faces first use them.
    const std::vector<int>& vertices() const { return verts_; }

private:
    const Eigen::MatrixX3d& V_;
    const Eigen::MatrixX3i& F_;
    std::vector<int> verts_;                 ///< used vertices
    Eigen::MatrixX3d P_;                     ///< their positions (rows of verts_)
    std::vector<std::vector<int>> around_;   ///< faces around each used vertex (by row of verts_)
};

}  // namespace mofrag::geometry
