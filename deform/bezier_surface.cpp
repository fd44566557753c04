#include "deform/bezier_surface.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>

#include "core/error.h"

namespace mofrag::deform {

void evaluate_patch(const ControlNet& b, double u, double v, Eigen::Vector3d* p, Eigen::Vector3d* du,
                    Eigen::Vector3d* dv) noexcept {
    const double l0 = 1 - u - v, l1 = u, l2 = v;
    if (p) {
        // Cubic Bernstein basis in net order.
        const double w[10] = {l0 * l0 * l0,      3 * l0 * l0 * l1, 3 * l0 * l0 * l2, 3 * l0 * l1 * l1,
                              6 * l0 * l1 * l2,  3 * l0 * l2 * l2, l1 * l1 * l1,     3 * l1 * l1 * l2,
                              3 * l1 * l2 * l2,  l2 * l2 * l2};
        Eigen::RowVector3d s = Eigen::RowVector3d::Zero();
        for (int k = 0; k < 10; ++k) s += w[k] * b.row(k);
        *p = s.transpose();
    }
    if (du || dv) {
        // Quadratic basis B²_ijk for (i,j,k) = 200,110,101,020,011,002.
        const int I[6] = {2, 1, 1, 0, 0, 0}, J[6] = {0, 1, 0, 2, 1, 0};
        const double q[6] = {l0 * l0, 2 * l0 * l1, 2 * l0 * l2, l1 * l1, 2 * l1 * l2, l2 * l2};
        Eigen::RowVector3d su = Eigen::RowVector3d::Zero(), sv = Eigen::RowVector3d::Zero();
        for (int k = 0; k < 6; ++k) {
            const int i = I[k], j = J[k];
            const Eigen::RowVector3d base = b.row(net_index(i + 1, j));
            su += q[k] * (b.row(net_index(i, j + 1)) - base);
            sv += q[k] * (b.row(net_index(i, j)) - base);
        }
        if (du) *du = 3 * su.transpose();
        if (dv) *dv = 3 * sv.transpose();
    }
}

Eigen::Vector3d patch_normal(const ControlNet& b, double u, double v) noexcept {
    Eigen::Vector3d du, dv;
    evaluate_patch(b, u, v, nullptr, &du, &dv);
    const Eigen::Vector3d n = du.cross(dv);
    const double l = n.norm();
    return l > 0 ? Eigen::Vector3d(n / l) : Eigen::Vector3d::Zero();
}

BezierSurface::BezierSurface(const ControlTriangulation& t, const Positions& rest)
    : tri_(t), T_(t.triangles), adj_(triangle_adjacency(t.triangles)) {
    const int n = static_cast<int>(rest.rows());
    if (tri_.domain.rows() != n) throw Error("control domain and rest markers differ in count");
    if (T_.rows() == 0) throw Error("control triangulation has no triangles");
    const auto nb = marker_neighbours(T_, n);
    gradients_.resize(static_cast<size_t>(n));
    J_.assign(static_cast<size_t>(n), Eigen::Matrix<double, 3, 2>::Zero());
    nets_.assign(static_cast<size_t>(3 * T_.rows()), ControlNet::Zero());
    std::vector<double> lengths;
    for (int m = 0; m < n; ++m) {
        const auto& ring = nb[static_cast<size_t>(m)];
        if (ring.empty()) continue;
        used_.push_back(m);
        // Weighted least squares of P_n − P_m ≈ J Δ + ½ Δᵀ H Δ over the 1-ring (Δ the domain
        // offset): quadratic terms remove the O(h) bias that curvature puts into a plane fit.
        const int k = static_cast<int>(ring.size());
        const bool quadratic = k >= 5;
        const int cols = quadratic ? 5 : 2;
        double h = 0;
        for (int j : ring) h += (tri_.domain.row(j) - tri_.domain.row(m)).norm();
        h /= k;
        Eigen::MatrixXd A(k, cols);
        Eigen::VectorXd w(k);
        for (int r = 0; r < k; ++r) {
            const Eigen::Vector2d d = (tri_.domain.row(ring[static_cast<size_t>(r)]) - tri_.domain.row(m)).transpose() / h;
            A(r, 0) = d.x();
            A(r, 1) = d.y();
            if (quadratic) {
                A(r, 2) = 0.5 * d.x() * d.x();
                A(r, 3) = d.x() * d.y();
                A(r, 4) = 0.5 * d.y() * d.y();
            }
            w[r] = 1.0 / std::max(d.squaredNorm(), 1e-12);
            lengths.push_back((rest.row(ring[static_cast<size_t>(r)]) - rest.row(m)).norm());
        }
        Eigen::MatrixXd N = A.transpose() * w.asDiagonal() * A;
        // Ridge on the curvature terms: a 1-ring of 5–7 markers fits them poorly, and an
        // over-fitted curvature tilts the tangent plane (0.1 chosen on the ICT benchmark).
        if (quadratic) N.diagonal().tail(3).array() += 0.1 * N.diagonal().head(2).mean();
        Eigen::MatrixXd G = N.ldlt().solve(A.transpose() * w.asDiagonal());  // cols × k
        if (!G.allFinite()) throw Error("tangent plane of marker " + std::to_string(m) + " is undetermined");
        Gradient& g = gradients_[static_cast<size_t>(m)];
        g.neighbours = ring;
        g.weights.resize(static_cast<size_t>(k));
        for (int r = 0; r < k; ++r) g.weights[static_cast<size_t>(r)] = G.block(0, r, 2, 1) / h;
    }
    if (!lengths.empty()) {
        std::nth_element(lengths.begin(), lengths.begin() + static_cast<long>(lengths.size() / 2), lengths.end());
        median_edge_ = lengths[lengths.size() / 2];
    }
    update(rest);
}

void BezierSurface::update(const Positions& P) noexcept {
    for (int m : used_) {
        const Gradient& g = gradients_[static_cast<size_t>(m)];
        Eigen::Matrix<double, 3, 2> J = Eigen::Matrix<double, 3, 2>::Zero();
        const Eigen::RowVector3d pm = P.row(m);
        for (size_t r = 0; r < g.neighbours.size(); ++r) {
            const Eigen::Vector3d d = (P.row(g.neighbours[r]) - pm).transpose();
            J.col(0) += g.weights[r].x() * d;
            J.col(1) += g.weights[r].y() * d;
        }
        J_[static_cast<size_t>(m)] = J;
    }
    for (int t = 0; t < macro_count(); ++t) build_macro(t, P);
}

// Clough–Tocher over the domain triangle (D0, D1, D2), split at its centroid. Rules, with q_s
// the point one third along micro-edge s → centre, m_s the interior point of micro-patch s,
// r_s the point two thirds along s → centre: C1 across a micro-edge requires
// q_s = (P_s + e_s⁺ + e_s⁻)/3 (tangent plane at the corner), r_s = (q_s + m_s + m_{s−1})/3 and
// centre = (r_0 + r_1 + r_2)/3; m_s makes the cross-boundary derivative along the macro edge
// linear in the edge parameter, so both triangles sharing the edge agree (C1 across macro edges).
void BezierSurface::build_macro(int t, const Positions& P) noexcept {
    Eigen::Vector2d D[3];
    Eigen::Vector3d V[3];
    const Eigen::Matrix<double, 3, 2>* J[3];
    for (int s = 0; s < 3; ++s) {
        const int m = T_(t, s);
        D[s] = tri_.domain.row(m).transpose();
        V[s] = P.row(m).transpose();
        J[s] = &J_[static_cast<size_t>(m)];
    }
    const Eigen::Vector2d C = (D[0] + D[1] + D[2]) / 3.0;
    Eigen::Vector3d ep[3], em[3], q[3], mid[3], r[3];
    for (int s = 0; s < 3; ++s) {
        const int a = s, b = (s + 1) % 3, c = (s + 2) % 3;
        ep[s] = V[a] + (*J[a]) * (D[b] - D[a]) / 3.0;  // towards the next corner
        em[s] = V[a] + (*J[a]) * (D[c] - D[a]) / 3.0;  // towards the previous corner
        q[s] = V[a] + (*J[a]) * (C - D[a]) / 3.0;
    }
    for (int s = 0; s < 3; ++s) {
        const int a = s, b = (s + 1) % 3;
        const Eigen::Vector3d E0 = V[a], E1 = ep[a], E2 = em[b], E3 = V[b];
        // Inward domain normal of the edge, written in directional barycentrics of (A, B, C).
        const Eigen::Vector2d e = D[b] - D[a];
        const Eigen::Vector2d w(-e.y(), e.x());
        Eigen::Matrix2d M;
        M.col(0) = D[b] - D[a];
        M.col(1) = C - D[a];
        const Eigen::Vector2d ab = M.inverse() * w;
        const double aB = ab.x(), aC = ab.y(), aA = -aB - aC;
        mid[s] = (aA * (E0 - 2 * E1 + E2) + aB * (E1 - 2 * E2 + E3) + aC * (q[a] + q[b])) / (2 * aC);
    }
    for (int s = 0; s < 3; ++s) r[s] = (q[s] + mid[s] + mid[(s + 2) % 3]) / 3.0;
    const Eigen::Vector3d centre = (r[0] + r[1] + r[2]) / 3.0;
    for (int s = 0; s < 3; ++s) {
        const int a = s, b = (s + 1) % 3;
        ControlNet& n = nets_[static_cast<size_t>(3 * t + s)];
        n.row(0) = V[a].transpose();       // b300
        n.row(1) = ep[a].transpose();      // b210
        n.row(2) = q[a].transpose();       // b201
        n.row(3) = em[b].transpose();      // b120
        n.row(4) = mid[s].transpose();     // b111
        n.row(5) = r[a].transpose();       // b102
        n.row(6) = V[b].transpose();       // b030
        n.row(7) = q[b].transpose();       // b021
        n.row(8) = r[b].transpose();       // b012
        n.row(9) = centre.transpose();     // b003
    }
}

}  // namespace mofrag::deform
