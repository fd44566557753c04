#include "deform/baselines.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>

#include "core/error.h"
#include "core/rigid_alignment.h"
#include "deform/projection.h"

#ifdef _OPENMP
#include <omp.h>
#endif

namespace mofrag::deform {

std::vector<int> rigid_rows(const MarkerLayout* layout, const std::vector<int>& used) {
    std::vector<int> rows;
    if (layout)
        for (int m : used) {
            if (m >= layout->size()) continue;
            const MarkerGroup g = (*layout)[m].group;
            if (g == MarkerGroup::Forehead || g == MarkerGroup::Nose || g == MarkerGroup::Jig) rows.push_back(m);
        }
    return rows.size() >= 3 ? rows : used;
}

void hold_invalid(const Positions& markers, const std::vector<SampleState>& state, Positions& current) noexcept {
    const Eigen::Index n = std::min<Eigen::Index>(markers.rows(), current.rows());
    for (Eigen::Index i = 0; i < n; ++i) {
        const bool usable = static_cast<size_t>(i) < state.size() && has_position(state[static_cast<size_t>(i)]);
        if (usable && markers.row(i).allFinite()) current.row(i) = markers.row(i);
    }
}

Eigen::VectorXd rigid_weights(int markers, const std::vector<int>& rows) {
    Eigen::VectorXd w = Eigen::VectorXd::Zero(markers);
    for (int r : rows)
        if (r >= 0 && r < markers) w[r] = 1;
    return w;
}

void rigid_fit(const Positions& rest, const Positions& current, const Eigen::VectorXd& weights, Eigen::Matrix3d* R,
               Eigen::Vector3d* t) noexcept {
    R->setIdentity();
    t->setZero();
    const Eigen::Index n = std::min(rest.rows(), current.rows());
    if (weights.size() < n) return;
    // Positions are row-major, so their transposes are 3 × n views: no copy.
    const auto T = rigid_alignment(rest.topRows(n).transpose(), current.topRows(n).transpose(), weights.data());
    if (!T) return;
    *R = T->linear();
    *t = T->translation();
}

namespace {

double kernel(double r, int k) { return k == 1 ? r : r * r * r; }

// Closest point of triangle (a, b, c) to x as barycentric coordinates (Ericson's regions).
Eigen::Vector3d closest_barycentric(const Eigen::Vector3d& x, const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                                    const Eigen::Vector3d& c) {
    const Eigen::Vector3d ab = b - a, ac = c - a, ap = x - a;
    const double d1 = ab.dot(ap), d2 = ac.dot(ap);
    if (d1 <= 0 && d2 <= 0) return {1, 0, 0};
    const Eigen::Vector3d bp = x - b;
    const double d3 = ab.dot(bp), d4 = ac.dot(bp);
    if (d3 >= 0 && d4 <= d3) return {0, 1, 0};
    const double vc = d1 * d4 - d3 * d2;
    if (vc <= 0 && d1 >= 0 && d3 <= 0) {
        const double v = d1 / (d1 - d3);
        return {1 - v, v, 0};
    }
    const Eigen::Vector3d cp = x - c;
    const double d5 = ab.dot(cp), d6 = ac.dot(cp);
    if (d6 >= 0 && d5 <= d6) return {0, 0, 1};
    const double vb = d5 * d2 - d1 * d6;
    if (vb <= 0 && d2 >= 0 && d6 <= 0) {
        const double w = d2 / (d2 - d6);
        return {1 - w, 0, w};
    }
    const double va = d3 * d6 - d5 * d4;
    if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) {
        const double w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return {0, 1 - w, w};
    }
    const double den = 1 / (va + vb + vc);
    const double v = vb * den, w = vc * den;
    return {1 - v - w, v, w};
}

Eigen::Matrix<double, 3, 4> triangle_frame(const Positions& P, const Eigen::Vector3i& t) {
    const Eigen::Vector3d a = P.row(t[0]).transpose(), b = P.row(t[1]).transpose(), c = P.row(t[2]).transpose();
    Eigen::Matrix<double, 3, 4> F;
    const Eigen::Vector3d e1 = (b - a).normalized();
    const Eigen::Vector3d e3 = (b - a).cross(c - a).normalized();
    F.col(0) = a;
    F.col(1) = e1;
    F.col(2) = e3.cross(e1);
    F.col(3) = e3;
    return F;
}

}  // namespace

// ---------------------------------------------------------------- RBF
RbfDeformer::RbfDeformer(const Mesh& neutral, const Positions& rest, const DeformOptions& options)
    : rest_(rest), current_(rest), V_rest_(neutral.V), threads_(options.threads) {
    const int n = static_cast<int>(rest.rows());
    const int k = options.rbf_exponent;
    Eigen::MatrixXd S = Eigen::MatrixXd::Zero(n + 4, n + 4);
    for (int i = 0; i < n; ++i) {
        for (int j = 0; j < n; ++j) S(i, j) = kernel((rest.row(i) - rest.row(j)).norm(), k);
        S(i, n) = S(n, i) = 1;
        for (int c = 0; c < 3; ++c) S(i, n + 1 + c) = S(n + 1 + c, i) = rest(i, c);
    }
    Eigen::FullPivLU<Eigen::MatrixXd> lu(S);
    if (lu.rank() < n + 4) throw Error("rbf: the rest markers are coplanar or repeated (kernel system is singular)");
    // Only the marker block of the inverse matters: the right-hand side is [D; 0].
    const Eigen::MatrixXd Sinv = lu.inverse().leftCols(n);  // (n + 4) × n
    const int nv = static_cast<int>(neutral.V.rows());
    M_.resize(nv, n);
#pragma omp parallel for schedule(static)
    for (int v = 0; v < nv; ++v) {
        Eigen::RowVectorXd phi(n + 4);
        for (int i = 0; i < n; ++i) phi[i] = kernel((neutral.V.row(v) - rest.row(i)).norm(), k);
        phi[n] = 1;
        for (int c = 0; c < 3; ++c) phi[n + 1 + c] = neutral.V(v, c);
        M_.row(v) = phi * Sinv;
    }
    D_.setZero(3, n);
}

void RbfDeformer::deform(const Positions& markers, const std::vector<SampleState>& state,
                         Eigen::MatrixX3d& V_out) noexcept {
    hold_invalid(markers, state, current_);
    const int n = static_cast<int>(rest_.rows());
    for (int i = 0; i < n; ++i) D_.col(i) = (current_.row(i) - rest_.row(i)).transpose();
    const int nv = static_cast<int>(V_rest_.rows());
    const double* M = M_.data();
    const double* D = D_.data();
    const double* vr = V_rest_.data();
    double* out = V_out.data();
    const Eigen::Index lo = V_out.rows(), ld = V_rest_.rows();
#ifdef _OPENMP
    const int nth = threads_ > 0 ? threads_ : omp_get_max_threads();
#pragma omp parallel for schedule(static) num_threads(nth)
#endif
    for (int v = 0; v < nv; ++v) {
        const double* m = M + static_cast<size_t>(v) * static_cast<size_t>(n);
        double x = 0, y = 0, z = 0;
#pragma omp simd reduction(+ : x, y, z)
        for (int i = 0; i < n; ++i) {
            x += m[i] * D[3 * i];
            y += m[i] * D[3 * i + 1];
            z += m[i] * D[3 * i + 2];
        }
        out[v] = vr[v] + x;
        out[v + lo] = vr[v + ld] + y;
        out[v + 2 * lo] = vr[v + 2 * ld] + z;
    }
}

// ---------------------------------------------------------------- linear
LinearDeformer::LinearDeformer(const Mesh& neutral, const ControlTriangulation& t, const Positions& rest,
                               const DeformOptions& options, const MarkerLayout* layout)
    : T_(t.triangles), rest_(rest), current_(rest), V_rest_(neutral.V), threads_(options.threads) {
    const int nt = static_cast<int>(T_.rows());
    frames_.resize(static_cast<size_t>(nt));
    std::vector<double> lengths;
    for (int f = 0; f < nt; ++f) {
        frames_[static_cast<size_t>(f)] = triangle_frame(rest, T_.row(f).transpose());
        for (int k = 0; k < 3; ++k) lengths.push_back((rest.row(T_(f, k)) - rest.row(T_(f, (k + 1) % 3))).norm());
    }
    std::nth_element(lengths.begin(), lengths.begin() + static_cast<long>(lengths.size() / 2), lengths.end());
    const double median = lengths[lengths.size() / 2];
    const double s0 = options.falloff_start * median, s1 = options.falloff_end * median;
    const Eigen::MatrixX3d N = neutral.N.rows() == neutral.V.rows() ? neutral.N : vertex_normals(neutral.V, neutral.F);
    const int nv = static_cast<int>(neutral.V.rows());
    att_.resize(static_cast<size_t>(nv));
    std::vector<signed char> vside, tside;
    if (layout) {
        vside = lip_sides(neutral, *layout, rest);
        tside = triangle_lip_sides(T_, *layout);
    }
#pragma omp parallel for schedule(dynamic, 256)
    for (int v = 0; v < nv; ++v) {
        const Eigen::Vector3d x = neutral.V.row(v).transpose();
        const Eigen::Vector3d vn = N.row(v).transpose();
        double best = INFINITY;
        bool best_wrong = true;
        const signed char side = vside.empty() ? 0 : vside[static_cast<size_t>(v)];
        Attach a{1, 0, 0, 0, 0, 0, 1, 0};
        for (int f = 0; f < nt; ++f) {
            const bool wrong = side != 0 && tside[static_cast<size_t>(f)] == -side;
            const Eigen::Vector3d A = rest.row(T_(f, 0)).transpose(), B = rest.row(T_(f, 1)).transpose(),
                                  C = rest.row(T_(f, 2)).transpose();
            const Eigen::Vector3d bc = closest_barycentric(x, A, B, C);
            const Eigen::Vector3d p = bc[0] * A + bc[1] * B + bc[2] * C;
            double score = (x - p).norm();
            const double cs = vn.dot(frames_[static_cast<size_t>(f)].col(3));
            score *= 1 + options.orientation_weight * (1 - cs) / 2;
            if ((best_wrong && !wrong) || (wrong == best_wrong && score < best)) {
                best = score;
                best_wrong = wrong;
                const auto& F = frames_[static_cast<size_t>(f)];
                const Eigen::Vector3d o = F.rightCols<3>().transpose() * (x - p);
                a = {bc[0], bc[1], bc[2], o.x(), o.y(), o.z(), 1 - smoothstep(s0, s1, std::hypot(o.x(), o.y())), f};
            }
        }
        att_[static_cast<size_t>(v)] = a;
    }
    std::vector<int> used;
    for (int f = 0; f < nt; ++f)
        for (int k = 0; k < 3; ++k) used.push_back(T_(f, k));
    std::sort(used.begin(), used.end());
    used.erase(std::unique(used.begin(), used.end()), used.end());
    rigid_weight_ = options.head_space ? Eigen::VectorXd::Zero(rest_.rows())
                                       : rigid_weights(static_cast<int>(rest_.rows()), rigid_rows(layout, used));
}

void LinearDeformer::deform(const Positions& markers, const std::vector<SampleState>& state,
                            Eigen::MatrixX3d& V_out) noexcept {
    hold_invalid(markers, state, current_);
    for (int f = 0; f < static_cast<int>(T_.rows()); ++f)
        frames_[static_cast<size_t>(f)] = triangle_frame(current_, T_.row(f).transpose());
    Eigen::Matrix3d R;
    Eigen::Vector3d tr;
    rigid_fit(rest_, current_, rigid_weight_, &R, &tr);
    const int nv = static_cast<int>(att_.size());
#ifdef _OPENMP
    const int nth = threads_ > 0 ? threads_ : omp_get_max_threads();
#pragma omp parallel for schedule(static) num_threads(nth)
#endif
    for (int v = 0; v < nv; ++v) {
        const Attach& a = att_[static_cast<size_t>(v)];
        const Eigen::Vector3i t = T_.row(a.tri).transpose();
        const auto& F = frames_[static_cast<size_t>(a.tri)];
        Eigen::Vector3d x = a.a * current_.row(t[0]).transpose() + a.b * current_.row(t[1]).transpose() +
                            a.c * current_.row(t[2]).transpose() + a.o1 * F.col(1) + a.o2 * F.col(2) +
                            a.o3 * F.col(3);
        if (a.w < 1) x = a.w * x + (1 - a.w) * (R * V_rest_.row(v).transpose() + tr);
        for (int c = 0; c < 3; ++c) V_out(v, c) = std::isfinite(x[c]) ? x[c] : V_rest_(v, c);
    }
}

}  // namespace mofrag::deform
