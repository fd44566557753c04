#include "geometry/closest_point.h"

#include <algorithm>
#include <cmath>
#include <numeric>

namespace mofrag::geometry {

// Closest point to p on triangle (a, b, c) (Ericson, Real-Time Collision Detection, 5.1.5).
Eigen::Vector3d closest_on_triangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                                    const Eigen::Vector3d& c) {
    const Eigen::Vector3d ab = b - a, ac = c - a, ap = p - a;
    const double d1 = ab.dot(ap), d2 = ac.dot(ap);
    if (d1 <= 0 && d2 <= 0) return a;
    const Eigen::Vector3d bp = p - b;
    const double d3 = ab.dot(bp), d4 = ac.dot(bp);
    if (d3 >= 0 && d4 <= d3) return b;
    const double vc = d1 * d4 - d3 * d2;
    if (vc <= 0 && d1 >= 0 && d3 <= 0) return a + d1 / (d1 - d3) * ab;
    const Eigen::Vector3d cp = p - c;
    const double d5 = ab.dot(cp), d6 = ac.dot(cp);
    if (d6 >= 0 && d5 <= d6) return c;
    const double vb = d5 * d2 - d1 * d6;
    if (vb <= 0 && d2 >= 0 && d6 <= 0) return a + d2 / (d2 - d6) * ac;
    const double va = d3 * d6 - d5 * d4;
    if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) return b + (d4 - d3) / ((d4 - d3) + (d5 - d6)) * (c - b);
    const double denom = 1 / (va + vb + vc);
    if (!std::isfinite(denom)) return a;  // a degenerate triangle: its first corner
    return a + ab * (vb * denom) + ac * (vc * denom);
}

SurfaceIndex::SurfaceIndex(const Eigen::MatrixX3d& V, const Eigen::MatrixX3i& F, const std::vector<int>& faces)
    : V_(V), F_(F) {
    std::vector<int> fs = faces;
    if (fs.empty()) {
        fs.resize(static_cast<size_t>(F.rows()));
        std::iota(fs.begin(), fs.end(), 0);
    }
    std::vector<int> row(static_cast<size_t>(V.rows()), -1);
    for (int f : fs)
        for (int k = 0; k < 3; ++k) {
            const int v = F(f, k);
            if (row[static_cast<size_t>(v)] < 0) {
                row[static_cast<size_t>(v)] = static_cast<int>(verts_.size());
                verts_.push_back(v);
                around_.emplace_back();
            }
            around_[static_cast<size_t>(row[static_cast<size_t>(v)])].push_back(f);
        }
    P_.resize(static_cast<Eigen::Index>(verts_.size()), 3);
    for (size_t i = 0; i < verts_.size(); ++i) P_.row(static_cast<Eigen::Index>(i)) = V.row(verts_[i]);
}

SurfaceIndex::Hit SurfaceIndex::closest(const Eigen::Vector3d& p) const {
    Hit h;
    if (verts_.empty()) return h;
    // The few nearest vertices: their faces hold the closest point on a mesh whose triangles
    // are not much larger than the query's distance (true of a face mesh near its skin).
    const Eigen::VectorXd d2 = (P_.rowwise() - p.transpose()).rowwise().squaredNorm();
    constexpr int kNear = 4;
    std::vector<std::pair<double, int>> best;
    for (Eigen::Index i = 0; i < d2.size(); ++i) {
        if (static_cast<int>(best.size()) < kNear || d2(i) < best.back().first) {
            best.emplace_back(d2(i), static_cast<int>(i));
            std::sort(best.begin(), best.end());
            if (static_cast<int>(best.size()) > kNear) best.pop_back();
        }
    }
    double bd = INFINITY;
    for (const auto& [dd, r] : best) {
        (void)dd;
        for (int f : around_[static_cast<size_t>(r)]) {
            const Eigen::Vector3d q = closest_on_triangle(p, V_.row(F_(f, 0)).transpose(), V_.row(F_(f, 1)).transpose(),
                                                          V_.row(F_(f, 2)).transpose());
            const double d = (q - p).squaredNorm();
            if (d < bd) {
                bd = d;
                h.point = q;
                h.face = f;
            }
        }
    }
    h.distance = std::sqrt(bd);
    double vd = INFINITY;
    for (int k = 0; k < 3; ++k) {
        const int v = F_(h.face, k);
        const double d = (V_.row(v).transpose() - h.point).squaredNorm();
        if (d < vd) {
            vd = d;
            h.vertex = v;
        }
    }
    return h;
}

}  // namespace mofrag::geometry
