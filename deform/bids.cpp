#include "deform/bids.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

#include "deform/baselines.h"

#include <opencv2/flann/flann.hpp>

#ifdef _OPENMP
#include <omp.h>
#endif

namespace mofrag::deform {

namespace {

// One patch's vertices [b, e) of the sorted arrays: B(u,v) + o1 e1 + o2 e2 + o3 n with the
// patch's 22 evaluation points broadcast, so the loop vectorises across vertices.
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__)
__attribute__((target_clones("arch=x86-64-v3", "default")))
#endif
void reconstruct_patch(const double* E, int b, int e, const double* __restrict U, const double* __restrict Vp,
                       const double* __restrict O1, const double* __restrict O2, const double* __restrict O3,
                       double* __restrict X, double* __restrict Y, double* __restrict Z) noexcept {
    const double* c0 = E;  // column-major 22 × 3
    const double* c1 = E + 22;
    const double* c2 = E + 44;
#pragma omp simd
    for (int i = b; i < e; ++i) {
        const double l1 = U[i], l2 = Vp[i], l0 = 1 - l1 - l2;
        const double l00 = l0 * l0, l11 = l1 * l1, l22 = l2 * l2;
        const double w0 = l00 * l0, w1 = 3 * l00 * l1, w2 = 3 * l00 * l2, w3 = 3 * l0 * l11, w4 = 6 * l0 * l1 * l2,
                     w5 = 3 * l0 * l22, w6 = l11 * l1, w7 = 3 * l11 * l2, w8 = 3 * l1 * l22, w9 = l22 * l2;
        const double q0 = l00, q1 = 2 * l0 * l1, q2 = 2 * l0 * l2, q3 = l11, q4 = 2 * l1 * l2, q5 = l22;
        // Written out per coordinate: a nested loop here keeps the compiler from vectorising.
#define MOFRAG_P(k) (w0 * k[0] + w1 * k[1] + w2 * k[2] + w3 * k[3] + w4 * k[4] + w5 * k[5] + w6 * k[6] + \
                     w7 * k[7] + w8 * k[8] + w9 * k[9])
#define MOFRAG_DU(k) (q0 * k[10] + q1 * k[11] + q2 * k[12] + q3 * k[13] + q4 * k[14] + q5 * k[15])
#define MOFRAG_DV(k) (q0 * k[16] + q1 * k[17] + q2 * k[18] + q3 * k[19] + q4 * k[20] + q5 * k[21])
        const double p[3] = {MOFRAG_P(c0), MOFRAG_P(c1), MOFRAG_P(c2)};
        const double du[3] = {MOFRAG_DU(c0), MOFRAG_DU(c1), MOFRAG_DU(c2)};
        const double dv[3] = {MOFRAG_DV(c0), MOFRAG_DV(c1), MOFRAG_DV(c2)};
#undef MOFRAG_P
#undef MOFRAG_DU
#undef MOFRAG_DV
        double n0 = du[1] * dv[2] - du[2] * dv[1], n1 = du[2] * dv[0] - du[0] * dv[2], n2 = du[0] * dv[1] - du[1] * dv[0];
        const double nn = n0 * n0 + n1 * n1 + n2 * n2, uu = du[0] * du[0] + du[1] * du[1] + du[2] * du[2];
        const double in = 1 / std::sqrt(nn + 1e-300), iu = 1 / std::sqrt(uu + 1e-300);  // never 1/0
        n0 *= in;
        n1 *= in;
        n2 *= in;
        const double e0 = du[0] * iu, e1 = du[1] * iu, e2 = du[2] * iu;
        const double f0 = n1 * e2 - n2 * e1, f1 = n2 * e0 - n0 * e2, f2 = n0 * e1 - n1 * e0;
        const double a = O1[i], bb = O2[i], cc = O3[i];
        X[i] = p[0] + a * e0 + bb * f0 + cc * n0;
        Y[i] = p[1] + a * e1 + bb * f1 + cc * n1;
        Z[i] = p[2] + a * e2 + bb * f2 + cc * n2;
    }
}

// Fall-off rows [b0, b1): out = rigid + w·(f·own + (1 − f)·Σ w_k D_k), rigid = R·rest + t.
// R column-major 3×3; rest as three planes of nb; own read from out where f > 0.
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__)
__attribute__((target_clones("arch=x86-64-v3", "default")))
#endif
void falloff_rows(const double* R, const double* t, int b0, int b1, int nb, const int* __restrict rows,
                  const double* __restrict rest, const double* __restrict weight, const double* __restrict follow,
                  const int* __restrict nbr, const double* __restrict nw, const double* __restrict disp,
                  double* __restrict out, Eigen::Index lo) noexcept {
    constexpr int K = 8;
    const double* bx = rest;
    const double* by = rest + nb;
    const double* bz = rest + 2 * static_cast<std::ptrdiff_t>(nb);
#pragma omp simd
    for (int b = b0; b < b1; ++b) {
        const double rx = R[0] * bx[b] + R[3] * by[b] + R[6] * bz[b] + t[0];
        const double ry = R[1] * bx[b] + R[4] * by[b] + R[7] * bz[b] + t[1];
        const double rz = R[2] * bx[b] + R[5] * by[b] + R[8] * bz[b] + t[2];
        double fx = 0, fy = 0, fz = 0;
        for (int c = 0; c < K; ++c) {
            const int a = 3 * nbr[b * K + c];
            const double wk = nw[b * K + c];
            fx += wk * disp[a];
            fy += wk * disp[a + 1];
            fz += wk * disp[a + 2];
        }
        const int i = rows[b];
        const double w = weight[b], f = follow[b];
        double dx = (1 - f) * fx, dy = (1 - f) * fy, dz = (1 - f) * fz;
        if (f > 0) {
            dx += f * (out[i] - rx);
            dy += f * (out[i + lo] - ry);
            dz += f * (out[i + 2 * lo] - rz);
        }
        const bool ok = std::isfinite(dx) && std::isfinite(dy) && std::isfinite(dz) && w > 0;
        out[i] = rx + (ok ? w * dx : 0.0);
        out[i + lo] = ry + (ok ? w * dy : 0.0);
        out[i + 2 * lo] = rz + (ok ? w * dz : 0.0);
    }
}

}  // namespace


BidsDeformer::BidsDeformer(const Mesh& neutral, const ControlTriangulation& t, const Positions& rest,
                           const DeformOptions& options, const MarkerLayout* layout)
    : surface_(t, rest), rest_(rest), current_(rest), V_rest_(neutral.V), threads_(options.threads) {
    ProjectionOptions po;
    po.samples = options.projection_samples;
    po.candidates = options.projection_candidates;
    po.newton_iterations = options.newton_iterations;
    po.orientation_weight = options.orientation_weight;
    po.falloff_start_mm = options.falloff_start * surface_.median_edge_length();
    po.falloff_end_mm = options.falloff_end * surface_.median_edge_length();
    if (layout) {
        po.vertex_side = lip_sides(neutral, *layout, rest);
        po.triangle_side = triangle_lip_sides(t.triangles, *layout);
    }
    const Eigen::MatrixX3d N = neutral.N.rows() == neutral.V.rows() ? neutral.N : vertex_normals(neutral.V, neutral.F);
    att_ = project_to_surface(surface_, neutral.V, N, po);
    setup_outside(po.falloff_start_mm, po.vertex_side);
    const int P = surface_.patch_count();
    const int nv = static_cast<int>(att_.size());
    // Vertices whose output needs their own surface point: all inside the surface, and those
    // beyond it that still follow their boundary frame (fully rigid or field-only ones do not).
    std::vector<char> on_surface(static_cast<size_t>(nv), 1);
    for (size_t b = 0; b < blend_.size(); ++b)
        if (att_[static_cast<size_t>(blend_[b])].weight <= 0 || follow_[b] <= 0) on_surface[static_cast<size_t>(blend_[b])] = 0;
    patch_begin_.assign(static_cast<size_t>(P) + 1, 0);
    int ns = 0;
    for (int i = 0; i < nv; ++i)
        if (on_surface[static_cast<size_t>(i)]) ++patch_begin_[static_cast<size_t>(att_[static_cast<size_t>(i)].patch) + 1], ++ns;
    for (int p = 0; p < P; ++p) patch_begin_[static_cast<size_t>(p) + 1] += patch_begin_[static_cast<size_t>(p)];
    std::vector<int> fill(patch_begin_.begin(), patch_begin_.end() - 1);
    for (auto* v : {&su_, &sv_, &so1_, &so2_, &so3_, &sx_, &sy_, &sz_}) v->assign(static_cast<size_t>(ns), 0.0);
    sidx_.assign(static_cast<size_t>(ns), 0);
    slot_.assign(static_cast<size_t>(nv), -1);
    for (int i = 0; i < nv; ++i) {
        if (!on_surface[static_cast<size_t>(i)]) continue;
        const SurfaceAttachment& a = att_[static_cast<size_t>(i)];
        const size_t k = static_cast<size_t>(fill[static_cast<size_t>(a.patch)]++);
        su_[k] = a.u;
        sv_[k] = a.v;
        so1_[k] = a.offset.x();
        so2_[k] = a.offset.y();
        so3_[k] = a.offset.z();
        sidx_[k] = i;
        slot_[static_cast<size_t>(i)] = static_cast<int>(k);
    }
    eval_nets_.resize(static_cast<size_t>(surface_.patch_count()));
    rigid_markers_ = rigid_rows(layout, surface_.used_markers());
}

void BidsDeformer::setup_outside(double falloff_start_mm, const std::vector<signed char>& side) {
    // Vertices beyond the surface's boundary (tangential offset in the boundary frame). Their
    // nearest boundary patch changes abruptly around a convex corner of the boundary, so
    // following it alone creases the skin there; they follow instead a smooth field: a
    // modified-Shepard average of the displacements of the nearest vertices inside the
    // surface (weights ((r − d)/(r d))², r the distance of the (K+1)-th: continuous as the
    // neighbour set changes), blended in from the boundary over falloff_start_mm. A vertex
    // of one lip never averages the other lip's vertices (the mouth is a hole in the surface).
    constexpr int K = kShepardNeighbours;
    const int nv = static_cast<int>(att_.size());
    const double eps = 1e-6 * std::max(1.0, surface_.median_edge_length());
    std::vector<int> inside;
    for (int i = 0; i < nv; ++i) {
        const SurfaceAttachment& a = att_[static_cast<size_t>(i)];
        const double tangential = std::hypot(a.offset.x(), a.offset.y());
        if (tangential > eps || a.weight < 1) {
            blend_.push_back(i);
            follow_.push_back(1 - smoothstep(0, std::max(falloff_start_mm, 1e-12), tangential));
        } else {
            inside.push_back(i);
        }
    }
    const int nb = static_cast<int>(blend_.size());
    const int ni = static_cast<int>(inside.size());
    shepard_idx_.assign(static_cast<size_t>(nb) * K, -1);
    shepard_w_.assign(static_cast<size_t>(nb) * K, 0.0);
    if (nb > 0 && ni > 0) {  // else: no field (the rows follow their own frame or the rigid motion)
        const bool sided = static_cast<int>(side.size()) == nv;
        const int kq = std::min(sided ? 6 * (K + 1) : K + 1, ni);
        std::vector<float> data(static_cast<size_t>(ni) * 3), query(static_cast<size_t>(nb) * 3);
        for (int j = 0; j < ni; ++j)
            for (int c = 0; c < 3; ++c) data[static_cast<size_t>(j) * 3 + static_cast<size_t>(c)] = static_cast<float>(V_rest_(inside[static_cast<size_t>(j)], c));
        for (int b = 0; b < nb; ++b)
            for (int c = 0; c < 3; ++c) query[static_cast<size_t>(b) * 3 + static_cast<size_t>(c)] = static_cast<float>(V_rest_(blend_[static_cast<size_t>(b)], c));
        std::vector<int> idx(static_cast<size_t>(nb) * static_cast<size_t>(kq), -1);
        std::vector<float> dst(static_cast<size_t>(nb) * static_cast<size_t>(kq), 0.0f);
        cvflann::Matrix<float> dm(data.data(), static_cast<size_t>(ni), 3), qm(query.data(), static_cast<size_t>(nb), 3);
        cvflann::KDTreeSingleIndex<cvflann::L2<float>> index(dm, cvflann::KDTreeSingleIndexParams(8));
        index.buildIndex();
        cvflann::Matrix<int> im(idx.data(), static_cast<size_t>(nb), static_cast<size_t>(kq));
        cvflann::Matrix<float> dmm(dst.data(), static_cast<size_t>(nb), static_cast<size_t>(kq));
        index.knnSearch(qm, im, dmm, kq, cvflann::SearchParams(-1, 0.0f, true));
        for (int b = 0; b < nb; ++b) {
            const Eigen::Vector3d x = V_rest_.row(blend_[static_cast<size_t>(b)]).transpose();
            const int* nb_idx = &idx[static_cast<size_t>(b) * static_cast<size_t>(kq)];
            double d[K + 1];
            int n = 0;
            const signed char my_side = sided ? side[static_cast<size_t>(blend_[static_cast<size_t>(b)])] : 0;
            int pick[K + 1];
            for (int c = 0; c < kq && n < K + 1; ++c) {
                if (nb_idx[c] < 0) break;
                const int j = inside[static_cast<size_t>(nb_idx[c])];
                if (my_side != 0 && side[static_cast<size_t>(j)] == -my_side) continue;
                pick[n] = j;
                d[n++] = (V_rest_.row(j).transpose() - x).norm();
            }
            if (n == 0) continue;
            const int used = std::min(n, K);
            const double r = n > K ? d[K] : d[n - 1] * 1.5 + 1e-9;  // (K+1)-th distance
            double sum = 0;
            double w[K];
            for (int c = 0; c < used; ++c) {
                const double dc = std::max(d[c], 1e-9);
                const double q = std::max(0.0, (r - dc) / (r * dc));
                w[c] = q * q;
                sum += w[c];
            }
            if (!(sum > 0)) {  // all at the cut-off radius: plain average
                for (int c = 0; c < used; ++c) w[c] = 1;
                sum = used;
            }
            for (int c = 0; c < used; ++c) {
                shepard_idx_[static_cast<size_t>(b) * K + static_cast<size_t>(c)] = pick[c];
                shepard_w_[static_cast<size_t>(b) * K + static_cast<size_t>(c)] = w[c] / sum;
            }
        }
    }
    // The inside vertices used as neighbours, each displaced once per frame: slots.
    std::vector<int> slot_of(static_cast<size_t>(nv), -1);
    for (int& a : shepard_idx_) {
        if (a < 0) continue;
        int& s = slot_of[static_cast<size_t>(a)];
        if (s < 0) {
            s = static_cast<int>(anchor_rows_.size());
            anchor_rows_.push_back(a);
        }
        a = s;
    }
    // Unused neighbour entries point at slot 0 with weight 0 (no branch per neighbour).
    for (size_t e = 0; e < shepard_idx_.size(); ++e)
        if (shepard_idx_[e] < 0) {
            shepard_idx_[e] = 0;
            shepard_w_[e] = 0;
        }
    anchor_disp_.assign(std::max<size_t>(1, anchor_rows_.size()) * 3, 0.0);
    blend_rest_.resize(static_cast<size_t>(nb) * 3);
    for (int b = 0; b < nb; ++b)
        for (int c = 0; c < 3; ++c) blend_rest_[static_cast<size_t>(c) * static_cast<size_t>(nb) + static_cast<size_t>(b)] = V_rest_(blend_[static_cast<size_t>(b)], c);
    blend_weight_.resize(static_cast<size_t>(nb));
    for (int b = 0; b < nb; ++b) blend_weight_[static_cast<size_t>(b)] = att_[static_cast<size_t>(blend_[static_cast<size_t>(b)])].weight;
}

std::vector<SurfacePatch> BidsDeformer::control_surface() const {
    std::vector<SurfacePatch> out(static_cast<size_t>(surface_.patch_count()));
    for (int p = 0; p < surface_.patch_count(); ++p) {
        SurfacePatch& s = out[static_cast<size_t>(p)];
        s.macro_triangle = p / 3;
        s.sub_patch = p % 3;
        const Eigen::Vector3i m = surface_.macro_markers(p);
        s.macro_markers = {m[0], m[1], m[2]};
        s.control = surface_.net(p);
    }
    return out;
}

void BidsDeformer::deform(const Positions& markers, const std::vector<SampleState>& state,
                          Eigen::MatrixX3d& V_out) noexcept {
    hold_invalid(markers, state, current_);
    surface_.update(current_);
    // Per-patch evaluation nets: the points and the two derivative difference nets, so a
    // vertex needs only 22 weighted sums.
    static constexpr int I[6] = {2, 1, 1, 0, 0, 0}, J[6] = {0, 1, 0, 2, 1, 0};
    for (int p = 0; p < surface_.patch_count(); ++p) {
        const ControlNet& b = surface_.net(p);
        auto& e = eval_nets_[static_cast<size_t>(p)];
        e.topRows<10>() = b;
        for (int k = 0; k < 6; ++k) {
            const auto base = b.row(net_index(I[k] + 1, J[k]));
            e.row(10 + k) = 3 * (b.row(net_index(I[k], J[k] + 1)) - base);
            e.row(16 + k) = 3 * (b.row(net_index(I[k], J[k])) - base);
        }
    }
    Eigen::Matrix3d R;
    Eigen::Vector3d tr;
    rigid_fit(rest_, current_, rigid_markers_, &R, &tr);
    const int P = surface_.patch_count();
    const Eigen::Matrix<double, 22, 3>* nets = eval_nets_.data();
    const int* begin = patch_begin_.data();
    double* out = V_out.data();
    const Eigen::Index lo = V_out.rows();
    const double* vr = V_rest_.data();
    const Eigen::Index ld = V_rest_.rows();
    const int* slot = slot_.data();
    const int nv = static_cast<int>(slot_.size());
    const double *sx = sx_.data(), *sy = sy_.data(), *sz = sz_.data();
    const int nb = static_cast<int>(blend_.size());
    // One parallel region: each patch evaluates its own vertices and scatters them to their
    // mesh rows (disjoint), then the fall-off rows are blended towards the rigid head motion.
#ifdef _OPENMP
    const int nth = threads_ > 0 ? threads_ : omp_get_max_threads();
#pragma omp parallel num_threads(nth)
#endif
    {
#ifdef _OPENMP
#pragma omp for schedule(dynamic, 4)
#endif
        for (int p = 0; p < P; ++p) {
            reconstruct_patch(nets[p].data(), begin[p], begin[p + 1], su_.data(), sv_.data(), so1_.data(),
                              so2_.data(), so3_.data(), sx_.data(), sy_.data(), sz_.data());
        }
        // Back to mesh order as a gather, so each thread writes its own contiguous rows.
#ifdef _OPENMP
#pragma omp for schedule(static)
#endif
        for (int i = 0; i < nv; ++i) {
            const int k = slot[i];
            if (k < 0) continue;  // written by the fall-off loop below
            const double x = sx[k], y = sy[k], z = sz[k];
            const bool ok = std::isfinite(x) && std::isfinite(y) && std::isfinite(z);  // never NaN out
            out[i] = ok ? x : vr[i];
            out[i + lo] = ok ? y : vr[i + ld];
            out[i + 2 * lo] = ok ? z : vr[i + 2 * ld];
        }
        // Displacements from the rigid motion of the inside vertices the fall-off field uses.
        const int na = static_cast<int>(anchor_rows_.size());
        double* ad = anchor_disp_.data();
#ifdef _OPENMP
#pragma omp for schedule(static)
#endif
        for (int s = 0; s < na; ++s) {
            const int a = anchor_rows_[static_cast<size_t>(s)];
            const Eigen::Vector3d ra = R * Eigen::Vector3d(vr[a], vr[a + ld], vr[a + 2 * ld]) + tr;
            for (int c = 0; c < 3; ++c) ad[3 * s + c] = out[a + c * lo] - ra[c];
        }
        // Fall-off rows, in chunks of one SIMD-friendly loop each.
        constexpr int kChunk = 256;
        const int nchunks = (nb + kChunk - 1) / kChunk;
#ifdef _OPENMP
#pragma omp for schedule(static)
#endif
        for (int ch = 0; ch < nchunks; ++ch) {
            const int b0 = ch * kChunk, b1 = std::min(nb, b0 + kChunk);
            falloff_rows(R.data(), tr.data(), b0, b1, nb, blend_.data(), blend_rest_.data(), blend_weight_.data(),
                         follow_.data(), shepard_idx_.data(), shepard_w_.data(), ad, out, lo);
        }
    }
}

}  // namespace mofrag::deform
