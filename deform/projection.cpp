#include "deform/projection.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <opencv2/flann/flann.hpp>
#include <queue>

namespace mofrag::deform {

Eigen::Matrix3d patch_frame(const ControlNet& b, double u, double v, Eigen::Vector3d* p) noexcept {
    Eigen::Vector3d du, dv;
    evaluate_patch(b, u, v, p, &du, &dv);
    Eigen::Matrix3d F;
    const Eigen::Vector3d e1 = du.normalized();
    const Eigen::Vector3d e3 = du.cross(dv).normalized();
    F.col(0) = e1;
    F.col(1) = e3.cross(e1);
    F.col(2) = e3;
    return F;
}

namespace {

void clamp_to_triangle(double& u, double& v) {
    u = std::max(u, 0.0);
    v = std::max(v, 0.0);
    const double s = u + v;
    if (s > 1) {
        const double t = std::clamp((u - v + 1) / 2, 0.0, 1.0);
        u = t;
        v = 1 - t;
    }
}

struct Candidate {
    double u, v, dist, score;
};

// Gauss–Newton on ½‖B(u,v) − x‖², each step clamped to the patch triangle. Gauss–Newton (no
// second-derivative term) is robust for the small offsets of a face mesh from its surface.
Candidate closest_on_patch(const ControlNet& b, const Eigen::Vector3d& x, double u, double v, int iterations) {
    Eigen::Vector3d p, du, dv;
    for (int it = 0; it < iterations; ++it) {
        evaluate_patch(b, u, v, &p, &du, &dv);
        const Eigen::Vector3d r = p - x;
        const double a = du.dot(du), c = du.dot(dv), d = dv.dot(dv);
        const double gu = du.dot(r), gv = dv.dot(r);
        const double det = a * d - c * c;
        if (!(det > 1e-300)) break;
        double su = -(d * gu - c * gv) / det, sv = -(a * gv - c * gu) / det;
        double nu = u + su, nv = v + sv;
        clamp_to_triangle(nu, nv);
        if (std::abs(nu - u) + std::abs(nv - v) < 1e-15) { u = nu; v = nv; break; }
        u = nu;
        v = nv;
    }
    evaluate_patch(b, u, v, &p, nullptr, nullptr);
    return {u, v, (p - x).norm(), 0};
}

}  // namespace

double smoothstep(double a, double b, double x) {
    if (x <= a) return 0;
    if (x >= b) return 1;
    const double t = (x - a) / (b - a);
    return t * t * (3 - 2 * t);
}

std::vector<SurfaceAttachment> project_to_surface(const BezierSurface& surface, const Eigen::MatrixX3d& V,
                                                  const Eigen::MatrixX3d& N, const ProjectionOptions& o) {
    const int P = surface.patch_count();
    const int n = std::max(o.samples, 2);
    std::vector<Eigen::Vector2d> uv;
    for (int i = 0; i <= n; ++i)
        for (int j = 0; i + j <= n; ++j) uv.emplace_back(static_cast<double>(i) / n, static_cast<double>(j) / n);
    const int S = static_cast<int>(uv.size());
    // The single kd-tree (exact, deterministic): the randomised forests would make the
    // attachment, hence the output, depend on the run.
    std::vector<float> samples(static_cast<size_t>(P * S * 3));
    for (int p = 0; p < P; ++p)
        for (int s = 0; s < S; ++s) {
            Eigen::Vector3d x;
            evaluate_patch(surface.net(p), uv[static_cast<size_t>(s)].x(), uv[static_cast<size_t>(s)].y(), &x, nullptr, nullptr);
            for (int k = 0; k < 3; ++k) samples[static_cast<size_t>((p * S + s) * 3 + k)] = static_cast<float>(x[k]);
        }
    const int nv = static_cast<int>(V.rows());
    const int k = std::min(std::max(o.candidates, 1), P * S);
    std::vector<float> query(static_cast<size_t>(nv) * 3);
    for (int i = 0; i < nv; ++i)
        for (int c = 0; c < 3; ++c) query[static_cast<size_t>(i) * 3 + static_cast<size_t>(c)] = static_cast<float>(V(i, c));
    std::vector<int> idx_data(static_cast<size_t>(nv) * static_cast<size_t>(k), -1);
    std::vector<float> dst_data(static_cast<size_t>(nv) * static_cast<size_t>(k));
    if (nv > 0) {
        cvflann::Matrix<float> data(samples.data(), static_cast<size_t>(P * S), 3);
        cvflann::KDTreeSingleIndex<cvflann::L2<float>> index(data, cvflann::KDTreeSingleIndexParams(8));
        index.buildIndex();
        cvflann::Matrix<float> q(query.data(), static_cast<size_t>(nv), 3);
        cvflann::Matrix<int> idx(idx_data.data(), static_cast<size_t>(nv), static_cast<size_t>(k));
        cvflann::Matrix<float> dst(dst_data.data(), static_cast<size_t>(nv), static_cast<size_t>(k));
        index.knnSearch(q, idx, dst, k, cvflann::SearchParams(-1, 0.0f, true));
    }
    std::vector<SurfaceAttachment> out(static_cast<size_t>(nv));
    const bool have_normals = N.rows() == V.rows();
    const bool sided = static_cast<int>(o.vertex_side.size()) == nv &&
                       static_cast<int>(o.triangle_side.size()) == surface.macro_count();
#pragma omp parallel for schedule(dynamic, 256)
    for (int i = 0; i < nv; ++i) {
        const Eigen::Vector3d x = V.row(i).transpose();
        Eigen::Vector3d vn = Eigen::Vector3d::Zero();
        if (have_normals) vn = N.row(i).transpose();
        int seen[64];
        int nseen = 0;
        Candidate best{0, 0, 0, INFINITY};
        int best_patch = 0;
        const signed char side = sided ? o.vertex_side[static_cast<size_t>(i)] : 0;
        bool best_wrong_side = true;
        // The closest point of patch p from parameters s0, scored by distance and orientation.
        auto candidate = [&](int p, const Eigen::Vector2d& s0) {
            Candidate cand = closest_on_patch(surface.net(p), x, s0.x(), s0.y(), o.newton_iterations);
            cand.score = cand.dist;
            if (vn.squaredNorm() > 0 && o.orientation_weight > 0) {
                const double cs = vn.dot(patch_normal(surface.net(p), cand.u, cand.v));
                cand.score *= 1 + o.orientation_weight * (1 - cs) / 2;
            }
            return cand;
        };
        for (int c = 0; c < k; ++c) {
            const int sidx = idx_data[static_cast<size_t>(i) * static_cast<size_t>(k) + static_cast<size_t>(c)];
            if (sidx < 0 || sidx >= P * S) continue;
            const int p = sidx / S;
            bool dup = false;
            for (int q = 0; q < nseen; ++q) dup |= seen[q] == p;
            if (dup || nseen >= 64) continue;
            seen[nseen++] = p;
            const Candidate cand = candidate(p, uv[static_cast<size_t>(sidx % S)]);
            const bool wrong = side != 0 && o.triangle_side[static_cast<size_t>(p / 3)] == -side;
            if ((best_wrong_side && !wrong) || (wrong == best_wrong_side && cand.score < best.score)) {
                best = cand;
                best_patch = p;
                best_wrong_side = wrong;
            }
        }
        // A lip's vertex whose nearest samples all lie on the other lip's patches (the inside of
        // a lip, close behind the other lip's front) is projected onto the best of the rest.
        if (side != 0 && best_wrong_side && o.other_lip_fallback) {
            for (int p = 0; p < P; ++p) {
                if (o.triangle_side[static_cast<size_t>(p / 3)] == -side) continue;
                int s_best = 0;
                float d_best = INFINITY;
                for (int s = 0; s < S; ++s) {
                    const float* y = &samples[static_cast<size_t>((p * S + s) * 3)];
                    const float dx = y[0] - query[static_cast<size_t>(i) * 3], dy = y[1] - query[static_cast<size_t>(i) * 3 + 1],
                                dz = y[2] - query[static_cast<size_t>(i) * 3 + 2];
                    const float d2 = dx * dx + dy * dy + dz * dz;
                    if (d2 < d_best) d_best = d2, s_best = s;
                }
                const Candidate cand = candidate(p, uv[static_cast<size_t>(s_best)]);
                if (best_wrong_side || cand.score < best.score) {
                    best = cand;
                    best_patch = p;
                    best_wrong_side = false;
                }
            }
        }
        SurfaceAttachment& a = out[static_cast<size_t>(i)];
        a.patch = best_patch;
        a.u = best.u;
        a.v = best.v;
        Eigen::Vector3d b;
        const Eigen::Matrix3d F = patch_frame(surface.net(best_patch), best.u, best.v, &b);
        a.offset = F.transpose() * (x - b);
        a.distance = (x - b).norm();
        const double tangential = std::hypot(a.offset.x(), a.offset.y());
        a.weight = 1 - smoothstep(o.falloff_start_mm, o.falloff_end_mm, tangential);
    }
    return out;
}

std::vector<signed char> lip_sides(const Mesh& mesh, const MarkerLayout& layout, const Positions& rest,
                                   double radius_mm) {
    const int nv = mesh.vertex_count();
    std::vector<signed char> side(static_cast<size_t>(nv), 0);
    if (layout.size() != rest.rows()) return side;
    std::vector<std::vector<std::pair<int, double>>> adj(static_cast<size_t>(nv));
    for (Eigen::Index f = 0; f < mesh.F.rows(); ++f)
        for (int k = 0; k < 3; ++k) {
            const int a = mesh.F(f, k), b = mesh.F(f, (k + 1) % 3);
            const double l = (mesh.V.row(a) - mesh.V.row(b)).norm();
            adj[static_cast<size_t>(a)].push_back({b, l});
            adj[static_cast<size_t>(b)].push_back({a, l});
        }
    auto geodesic = [&](MarkerGroup g) {
        std::vector<double> d(static_cast<size_t>(nv), INFINITY);
        using Item = std::pair<double, int>;
        std::priority_queue<Item, std::vector<Item>, std::greater<Item>> q;
        for (int m : layout.indices_in(g)) {
            Eigen::Index v = 0;
            (mesh.V.rowwise() - rest.row(m)).rowwise().squaredNorm().minCoeff(&v);
            const double d0 = (mesh.V.row(v) - rest.row(m)).norm();
            if (d0 < d[static_cast<size_t>(v)]) {
                d[static_cast<size_t>(v)] = d0;
                q.push({d0, static_cast<int>(v)});
            }
        }
        while (!q.empty()) {
            const auto [dv, v] = q.top();
            q.pop();
            if (dv > d[static_cast<size_t>(v)] || dv > radius_mm) continue;
            for (const auto& [w, l] : adj[static_cast<size_t>(v)])
                if (dv + l < d[static_cast<size_t>(w)]) {
                    d[static_cast<size_t>(w)] = dv + l;
                    q.push({dv + l, w});
                }
        }
        return d;
    };
    if (layout.indices_in(MarkerGroup::LipUpper).empty() || layout.indices_in(MarkerGroup::LipLower).empty()) return side;
    const auto up = geodesic(MarkerGroup::LipUpper), low = geodesic(MarkerGroup::LipLower);
    for (int v = 0; v < nv; ++v) {
        const double a = up[static_cast<size_t>(v)], b = low[static_cast<size_t>(v)];
        if (std::min(a, b) > radius_mm) continue;
        if (a + 2 < b) side[static_cast<size_t>(v)] = 1;
        else if (b + 2 < a) side[static_cast<size_t>(v)] = -1;
    }
    return side;
}

std::vector<signed char> triangle_lip_sides(const Eigen::MatrixX3i& T, const MarkerLayout& layout) {
    std::vector<signed char> side(static_cast<size_t>(T.rows()), 0);
    for (Eigen::Index t = 0; t < T.rows(); ++t)
        for (int k = 0; k < 3; ++k) {
            if (T(t, k) < 0 || T(t, k) >= layout.size()) continue;
            const MarkerGroup g = layout[T(t, k)].group;
            if (g == MarkerGroup::LipUpper) side[static_cast<size_t>(t)] = 1;
            if (g == MarkerGroup::LipLower) side[static_cast<size_t>(t)] = -1;
        }
    return side;
}

}  // namespace mofrag::deform
