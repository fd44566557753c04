#pragma once
// Internals of BidsDeformer: the per-frame SIMD kernels and the data layout they run on.
// Included only by deform/bids.cpp (everything here has internal linkage); users see
// deform/bids.h.
#include <Eigen/Core>
#include <cmath>
#include <cstring>
#include <memory>
#include <vector>

#include "deform/bezier_surface.h"

namespace mofrag::deform {
namespace {

/// Four doubles, 32-byte aligned: x, y, z and padding, one vector load.
struct alignas(32) Quad {
    double v[4];
};

/// The per-frame work of one contiguous block of mesh rows, done by one thread from the
/// frame's markers alone (its own copy of the moved surface and of the evaluation nets):
/// no barrier and no cache line written by two threads. Any number of blocks gives the
/// same bits. Surface points are sorted by patch and, within a patch, those on the
/// surface first (structure of arrays, so each patch is one SIMD loop with its net
/// broadcast); they are the block's rows that need their own point plus the field anchors
/// of its fall-off rows that lie in other blocks (evaluated twice).
struct Block {
    int r0 = 0, r1 = 0;                     ///< mesh rows [r0, r1)
    int b0 = 0, b1 = 0;                     ///< its fall-off rows [b0, b1) (indices into the fall-off rows)
    std::vector<double> su, sv, so1, so2, so3;  ///< sorted: patch parameters and offsets
    std::vector<double> sx, sy, sz;         ///< sorted: reconstructed positions
    std::vector<int> patch_begin;           ///< 2 #patches + 1 offsets: per patch, on the surface, then off it
    std::vector<int> gather_slot;           ///< per row of the block: its sorted entry, or −1 (a fall-off row)
    /// Anchors (inside vertices the block's fields use), grouped by patch (#patches + 1
    /// offsets): sorted entry and rest position; their displacement from the rigid head
    /// motion is computed once per frame, right after their patch.
    std::vector<int> anchor_begin, anchor_slot;
    std::vector<Quad> anchor_rest, anchor_disp;
    std::vector<int> patches;               ///< the patches with points in the block
    std::vector<Eigen::Matrix<double, 22, 3>> eval;  ///< per patch (those of `patches`): 10 points, 6 d/du, 6 d/dv
    std::unique_ptr<BezierSurface> surface; ///< the moved surface (none for the first block: the deformer's own)
};

// The patch's point and the two derivative sums at barycentric (l0, l1, l2), from its 22
// evaluation points (column-major 22 × 3 in c0, c1, c2). Written out per coordinate: a nested
// loop here keeps the compiler from vectorising.
#define MOFRAG_PATCH_SUMS(l1_, l2_)                                                                              \
    const double l1 = (l1_), l2 = (l2_), l0 = 1 - l1 - l2;                                                   \
    const double l00 = l0 * l0, l11 = l1 * l1, l22 = l2 * l2;                                                  \
    const double w0 = l00 * l0, w1 = 3 * l00 * l1, w2 = 3 * l00 * l2, w3 = 3 * l0 * l11, w4 = 6 * l0 * l1 * l2, \
                 w5 = 3 * l0 * l22, w6 = l11 * l1, w7 = 3 * l11 * l2, w8 = 3 * l1 * l22, w9 = l22 * l2;        \
    const double q0 = l00, q1 = 2 * l0 * l1, q2 = 2 * l0 * l2, q3 = l11, q4 = 2 * l1 * l2, q5 = l22;          \
    const double p[3] = {MOFRAG_P(c0), MOFRAG_P(c1), MOFRAG_P(c2)};                                            \
    const double du[3] = {MOFRAG_DU(c0), MOFRAG_DU(c1), MOFRAG_DU(c2)};                                        \
    const double dv[3] = {MOFRAG_DV(c0), MOFRAG_DV(c1), MOFRAG_DV(c2)};                                        \
    const double n0 = du[1] * dv[2] - du[2] * dv[1], n1 = du[2] * dv[0] - du[0] * dv[2],                       \
                 n2 = du[0] * dv[1] - du[1] * dv[0];                                                           \
    const double nn = n0 * n0 + n1 * n1 + n2 * n2
#define MOFRAG_P(k) (w0 * k[0] + w1 * k[1] + w2 * k[2] + w3 * k[3] + w4 * k[4] + w5 * k[5] + w6 * k[6] + \
                     w7 * k[7] + w8 * k[8] + w9 * k[9])
#define MOFRAG_DU(k) (q0 * k[10] + q1 * k[11] + q2 * k[12] + q3 * k[13] + q4 * k[14] + q5 * k[15])
#define MOFRAG_DV(k) (q0 * k[16] + q1 * k[17] + q2 * k[18] + q3 * k[19] + q4 * k[20] + q5 * k[21])

// One patch's vertices [b, e) that sit on the surface: B(u,v) + o3 n, with the patch's 22
// evaluation points broadcast, so the loop vectorises across vertices (one square root and
// one division each).
// The hot kernels are built for AVX-512, AVX2 and baseline x86-64, picked at load time.
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__)
#define MOFRAG_KERNEL_CLONES __attribute__((target_clones("arch=x86-64-v4", "arch=x86-64-v3", "default")))
#else
#define MOFRAG_KERNEL_CLONES
#endif

MOFRAG_KERNEL_CLONES
void reconstruct_normal(const double* E, int b, int e, const double* __restrict U, const double* __restrict Vp,
                        const double* __restrict O3, double* __restrict X, double* __restrict Y,
                        double* __restrict Z) noexcept {
    const double *c0 = E, *c1 = E + 22, *c2 = E + 44;  // column-major 22 × 3
#pragma omp simd
    for (int i = b; i < e; ++i) {
        MOFRAG_PATCH_SUMS(U[i], Vp[i]);
        const double s = O3[i] / std::sqrt(nn + 1e-300);  // never 1/0
        X[i] = p[0] + s * n0;
        Y[i] = p[1] + s * n1;
        Z[i] = p[2] + s * n2;
    }
}

// The patch's vertices [b, e) with a tangential offset too (beyond the boundary):
// B(u,v) + o1 e1 + o2 e2 + o3 n, e1 = du/|du|, e2 = n × e1 = (N × du)/(|N| |du|).
MOFRAG_KERNEL_CLONES
void reconstruct_frame(const double* E, int b, int e, const double* __restrict U, const double* __restrict Vp,
                       const double* __restrict O1, const double* __restrict O2, const double* __restrict O3,
                       double* __restrict X, double* __restrict Y, double* __restrict Z) noexcept {
    const double *c0 = E, *c1 = E + 22, *c2 = E + 44;  // column-major 22 × 3
#pragma omp simd
    for (int i = b; i < e; ++i) {
        MOFRAG_PATCH_SUMS(U[i], Vp[i]);
        const double uu = du[0] * du[0] + du[1] * du[1] + du[2] * du[2];
        const double ln = std::sqrt(nn + 1e-300), lu = std::sqrt(uu + 1e-300);  // never 1/0
        const double inv = 1 / (ln * lu);
        const double a = O1[i] * ln * inv, bb = O2[i] * inv, cc = O3[i] * lu * inv;  // o1/|du|, o2/(|N||du|), o3/|N|
        const double f0 = n1 * du[2] - n2 * du[1], f1 = n2 * du[0] - n0 * du[2], f2 = n0 * du[1] - n1 * du[0];
        X[i] = p[0] + a * du[0] + bb * f0 + cc * n0;
        Y[i] = p[1] + a * du[1] + bb * f1 + cc * n1;
        Z[i] = p[2] + a * du[2] + bb * f2 + cc * n2;
    }
}
#undef MOFRAG_PATCH_SUMS
#undef MOFRAG_P
#undef MOFRAG_DU
#undef MOFRAG_DV

// x, y, z, 0 in one register (the GCC / Clang vector extension: AVX where the clone has it,
// two SSE halves otherwise).
typedef double V4 __attribute__((vector_size(32)));

#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wpsabi"  // internal: no ABI crosses this file
inline V4 load4(const double* p) noexcept {
    V4 r;
    std::memcpy(&r, p, sizeof r);
    return r;
}

// Fall-off rows [b0, b1): out = rigid + w f (own − rigid) + Σ_k w (1 − f) w_k D_k, rigid =
// R rest + t (R columns and t in `Rt`, four doubles each); D_k the anchors' displacements.
// One row at a time with x, y, z in one vector: the field is a short sparse sum (no gathers).
MOFRAG_KERNEL_CLONES
void falloff_rows(const double* Rt, int b0, int b1, const int* __restrict rows, const double* __restrict rest,
                  const double* __restrict own_share, const int* __restrict own_slot, const int* __restrict fb,
                  const int* __restrict fa, const double* __restrict fw, const double* __restrict disp,
                  const double* __restrict sx, const double* __restrict sy, const double* __restrict sz,
                  double* __restrict out, Eigen::Index lo) noexcept {
    const V4 c0 = load4(Rt), c1 = load4(Rt + 4), c2 = load4(Rt + 8), t = load4(Rt + 12);
    for (int b = b0; b < b1; ++b) {
        const V4 p = load4(rest + 4 * static_cast<std::ptrdiff_t>(b));
        const V4 r = c0 * p[0] + c1 * p[1] + c2 * p[2] + t;
        V4 d0 = {0, 0, 0, 0}, d1 = {0, 0, 0, 0};  // two sums: shorter dependency chains
        int e = fb[b];
        const int end = fb[b + 1];
        for (; e + 1 < end; e += 2) {
            d0 += fw[e] * load4(disp + 4 * static_cast<std::ptrdiff_t>(fa[e]));
            d1 += fw[e + 1] * load4(disp + 4 * static_cast<std::ptrdiff_t>(fa[e + 1]));
        }
        if (e < end) d0 += fw[e] * load4(disp + 4 * static_cast<std::ptrdiff_t>(fa[e]));
        V4 d = d0 + d1;
        const int k = own_slot[b];
        if (k >= 0) {
            const V4 own = {sx[k], sy[k], sz[k], 0};
            d += own_share[b] * (own - r);
        }
        const bool ok = std::isfinite(d[0]) && std::isfinite(d[1]) && std::isfinite(d[2]);
        const int i = rows[b];
        out[i] = r[0] + (ok ? d[0] : 0.0);
        out[i + lo] = r[1] + (ok ? d[1] : 0.0);
        out[i + 2 * lo] = r[2] + (ok ? d[2] : 0.0);
    }
}

#pragma GCC diagnostic pop

}  // namespace
}  // namespace mofrag::deform
