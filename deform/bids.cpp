#include "deform/bids.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <chrono>
#include <cstring>

#include "deform/baselines.h"
#include "deform/detail/bids_kernels.h"

#include <opencv2/flann/flann.hpp>

#ifdef _OPENMP
#include <omp.h>
#endif

namespace mofrag::deform {

namespace {

constexpr int kShepardNeighbours = 8;

/// Mesh rows beyond the surface's boundary (or weight < 1) and their smooth field.
struct Outside {
    std::vector<int> rows;       ///< mesh rows beyond the boundary (or weight < 1)
    std::vector<double> follow;  ///< per row: share f of its own boundary frame (1 at the boundary)
    std::vector<int> nbr;        ///< per row: kShepardNeighbours inside mesh rows (−1 unused)
    std::vector<double> nw;      ///< ... and their normalised weights
};

/// How each fall-off row mixes its own boundary frame and the field, and which rows need
/// their own surface point.
struct Shares {
    std::vector<double> own, field;  ///< per fall-off row: w f (own frame), w (1 − f) (field)
    std::vector<int> blend_of;       ///< per mesh row: its fall-off row, or −1
    /// Per mesh row: needs its own surface point (all inside the surface, and those beyond it
    /// that still follow their boundary frame; fully rigid or field-only ones do not).
    std::vector<char> on_surface;
};

/// Field terms of fall-off row b that carry weight.
int field_count(const Outside& outside, const Shares& shares, int b) {
    constexpr int K = kShepardNeighbours;
    int n = 0;
    for (int c = 0; c < K; ++c) {
        const size_t e = static_cast<size_t>(b) * K + static_cast<size_t>(c);
        n += outside.nbr[e] >= 0 && shares.field[static_cast<size_t>(b)] * outside.nw[e] > 0;
    }
    return n;
}

}  // namespace

struct BidsDeformer::Impl {
    Impl(const Mesh& neutral, const ControlTriangulation& t, const Positions& rest, const DeformOptions& options,
         const MarkerLayout* layout);

    // Set-up stages, in the order the constructor runs them.
    ProjectionOptions projection_options(const Mesh& neutral, const ControlTriangulation& t,
                                         const DeformOptions& options, const MarkerLayout* layout) const;
    void project_vertices(const Mesh& neutral, const ProjectionOptions& po);
    Outside falloff_field(double falloff_start_mm, const std::vector<signed char>& side,
                          const std::vector<signed char>& triangle_side) const;
    Shares falloff_shares(const Outside& outside) const;
    void store_falloff_rows(const Outside& outside, const Shares& shares);
    std::vector<double> row_costs(const Outside& outside, const Shares& shares) const;
    int block_count() const;
    void build_blocks(const std::vector<double>& prefix, int nblocks, const Outside& outside, const Shares& shares);
    void layout_block(Block& B, const Outside& outside, const Shares& shares, std::vector<int>& slot,
                      std::vector<int>& anchor_of);
    void sort_block_points(Block& B, const std::vector<int>& points, std::vector<int>& slot) const;
    void place_block_anchors(Block& B, std::vector<int>& anchors, const std::vector<int>& slot,
                             std::vector<int>& anchor_of) const;
    void block_falloff_terms(const Block& B, const Outside& outside, const Shares& shares,
                             const std::vector<int>& slot, const std::vector<int>& anchor_of);
    void calibrate(const std::vector<double>& prefix, int nblocks, const Outside& outside, const Shares& shares);

    // Per frame.
    void deform(const Positions& markers, const std::vector<SampleState>& state, Eigen::MatrixX3d& V_out) noexcept;
    void run_block(Block& B, const double* Rt, double* out, Eigen::Index lo) noexcept;
    static void fill_eval_nets(const BezierSurface& surface, Block& B) noexcept;
    std::vector<double> block_times(int frames);  ///< per block, ns (set-up only; see calibrate)

    std::vector<Block> blocks_;
    /// Fall-off rows (beyond the surface's boundary, or weight < 1), in mesh order, for each:
    /// the mesh row, its rest position, the share w·f of its own boundary frame and that
    /// point's sorted entry in its block (−1 when the share is 0), and its field: block anchors
    /// with weights w·(1 − f)·w_k (compressed rows; none for rigid rows).
    std::vector<int> blend_;
    std::vector<Quad> blend_rest_;
    std::vector<double> own_share_;
    std::vector<int> own_slot_;
    std::vector<int> field_begin_, field_anchor_;
    std::vector<double> field_w_;
    BezierSurface surface_;
    Positions rest_;
    Positions current_;          ///< markers with invalid ones held
    Eigen::MatrixX3d V_rest_;
    std::vector<SurfaceAttachment> att_;
    Eigen::VectorXd rigid_weight_;  ///< #markers: 1 on the rigid rows
    int threads_ = 0;
};

// ---- set-up ---------------------------------------------------------------------------

BidsDeformer::Impl::Impl(const Mesh& neutral, const ControlTriangulation& t, const Positions& rest,
                         const DeformOptions& options, const MarkerLayout* layout)
    : surface_(t, rest), rest_(rest), current_(rest), V_rest_(neutral.V), threads_(options.threads) {
    const ProjectionOptions po = projection_options(neutral, t, options, layout);
    project_vertices(neutral, po);
    const Outside outside = falloff_field(po.falloff_start_mm, po.vertex_side, po.triangle_side);
    const Shares shares = falloff_shares(outside);
    const std::vector<double> prefix = row_costs(outside, shares);
    store_falloff_rows(outside, shares);
    // In head space no marker weighs in: the fit is the identity (see rigid_fit).
    rigid_weight_ = options.head_space ? Eigen::VectorXd::Zero(rest_.rows())
                                       : rigid_weights(static_cast<int>(rest_.rows()), rigid_rows(layout, surface_.used_markers()));
    const int nblocks = block_count();
    build_blocks(prefix, nblocks, outside, shares);
    if (nblocks > 1) calibrate(prefix, nblocks, outside, shares);
}

ProjectionOptions BidsDeformer::Impl::projection_options(const Mesh& neutral, const ControlTriangulation& t,
                                                         const DeformOptions& options,
                                                         const MarkerLayout* layout) const {
    ProjectionOptions po;
    po.samples = options.projection_samples;
    po.candidates = options.projection_candidates;
    po.newton_iterations = options.newton_iterations;
    po.orientation_weight = options.orientation_weight;
    po.falloff_start_mm = options.falloff_start * surface_.median_edge_length();
    po.falloff_end_mm = options.falloff_end * surface_.median_edge_length();
    po.other_lip_fallback = options.other_lip_fallback;
    if (layout && options.lip_sides) {
        po.vertex_side = lip_sides(neutral, *layout, rest_);
        po.triangle_side = triangle_lip_sides(t.triangles, *layout);
    }
    return po;
}

void BidsDeformer::Impl::project_vertices(const Mesh& neutral, const ProjectionOptions& po) {
    const Eigen::MatrixX3d N = neutral.N.rows() == neutral.V.rows() ? neutral.N : vertex_normals(neutral.V, neutral.F);
    att_ = project_to_surface(surface_, neutral.V, N, po);
}

Outside BidsDeformer::Impl::falloff_field(double falloff_start_mm, const std::vector<signed char>& side,
                                          const std::vector<signed char>& triangle_side) const {
    // Vertices beyond the surface's boundary (tangential offset in the boundary frame). Their
    // nearest boundary patch changes abruptly around a convex corner of the boundary, so
    // following it alone creases the skin there; they follow instead a smooth field: a
    // modified-Shepard average of the displacements of the nearest vertices inside the
    // surface (weights ((r − d)/(r d))², r the distance of the (K+1)-th: continuous as the
    // neighbour set changes), blended in from the boundary over falloff_start_mm. A vertex
    // of one lip never averages the other lip's vertices (the mouth is a hole in the surface),
    // nor the vertices that ride the other lip's control triangles without being on that lip
    // (teeth and mouth lining behind it: on a real take the lower lip's top followed the
    // upper teeth up as the mouth opened).
    constexpr int K = kShepardNeighbours;
    Outside out;
    const int nv = static_cast<int>(att_.size());
    const double eps = 1e-6 * std::max(1.0, surface_.median_edge_length());
    std::vector<int> inside;
    for (int i = 0; i < nv; ++i) {
        const SurfaceAttachment& a = att_[static_cast<size_t>(i)];
        const double tangential = std::hypot(a.offset.x(), a.offset.y());
        if (tangential > eps || a.weight < 1) {
            out.rows.push_back(i);
            out.follow.push_back(1 - smoothstep(0, std::max(falloff_start_mm, 1e-12), tangential));
        } else {
            inside.push_back(i);
        }
    }
    const int nb = static_cast<int>(out.rows.size());
    const int ni = static_cast<int>(inside.size());
    out.nbr.assign(static_cast<size_t>(nb) * K, -1);
    out.nw.assign(static_cast<size_t>(nb) * K, 0.0);
    if (nb == 0 || ni == 0) return out;  // no field (the rows follow their own frame or the rigid motion)
    const bool sided = static_cast<int>(side.size()) == nv;
    // The side a vertex moves with: its lip's, else that of the control triangle it rides.
    auto moves_with = [&](int j) -> signed char {
        const signed char s = side[static_cast<size_t>(j)];
        if (s != 0) return s;
        const int t = att_[static_cast<size_t>(j)].patch / 3;
        return t >= 0 && t < static_cast<int>(triangle_side.size()) ? triangle_side[static_cast<size_t>(t)] : 0;
    };
    const int kq = std::min(sided ? 6 * (K + 1) : K + 1, ni);
    std::vector<float> data(static_cast<size_t>(ni) * 3), query(static_cast<size_t>(nb) * 3);
    for (int j = 0; j < ni; ++j)
        for (int c = 0; c < 3; ++c) data[static_cast<size_t>(j) * 3 + static_cast<size_t>(c)] = static_cast<float>(V_rest_(inside[static_cast<size_t>(j)], c));
    for (int b = 0; b < nb; ++b)
        for (int c = 0; c < 3; ++c) query[static_cast<size_t>(b) * 3 + static_cast<size_t>(c)] = static_cast<float>(V_rest_(out.rows[static_cast<size_t>(b)], c));
    std::vector<int> idx(static_cast<size_t>(nb) * static_cast<size_t>(kq), -1);
    std::vector<float> dst(static_cast<size_t>(nb) * static_cast<size_t>(kq), 0.0f);
    cvflann::Matrix<float> dm(data.data(), static_cast<size_t>(ni), 3), qm(query.data(), static_cast<size_t>(nb), 3);
    cvflann::KDTreeSingleIndex<cvflann::L2<float>> index(dm, cvflann::KDTreeSingleIndexParams(8));
    index.buildIndex();
    cvflann::Matrix<int> im(idx.data(), static_cast<size_t>(nb), static_cast<size_t>(kq));
    cvflann::Matrix<float> dmm(dst.data(), static_cast<size_t>(nb), static_cast<size_t>(kq));
    index.knnSearch(qm, im, dmm, kq, cvflann::SearchParams(-1, 0.0f, true));
    for (int b = 0; b < nb; ++b) {
        const Eigen::Vector3d x = V_rest_.row(out.rows[static_cast<size_t>(b)]).transpose();
        const int* nb_idx = &idx[static_cast<size_t>(b) * static_cast<size_t>(kq)];
        double d[K + 1];
        int n = 0;
        const signed char my_side = sided ? side[static_cast<size_t>(out.rows[static_cast<size_t>(b)])] : 0;
        int pick[K + 1];
        auto collect = [&](const int* ids, int count) {
            n = 0;
            for (int c = 0; c < count && n < K + 1; ++c) {
                if (ids[c] < 0) break;
                const int j = inside[static_cast<size_t>(ids[c])];
                if (my_side != 0 && moves_with(j) == -my_side) continue;
                pick[n] = j;
                d[n++] = (V_rest_.row(j).transpose() - x).norm();
            }
        };
        collect(nb_idx, kq);
        if (my_side != 0 && n < K + 1 && kq < ni) {
            // Inside a lip, behind the other lip's front: its nearest vertices are nearly all the
            // other lip's; look further for its own.
            const int wide = std::min(64 * (K + 1), ni);
            std::vector<int> widx(static_cast<size_t>(wide), -1);
            std::vector<float> wdst(static_cast<size_t>(wide), 0.0f);
            cvflann::Matrix<float> q1(&query[static_cast<size_t>(b) * 3], 1, 3);
            cvflann::Matrix<int> wi(widx.data(), 1, static_cast<size_t>(wide));
            cvflann::Matrix<float> wd(wdst.data(), 1, static_cast<size_t>(wide));
            index.knnSearch(q1, wi, wd, wide, cvflann::SearchParams(-1, 0.0f, true));
            collect(widx.data(), wide);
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
            out.nbr[static_cast<size_t>(b) * K + static_cast<size_t>(c)] = pick[c];
            out.nw[static_cast<size_t>(b) * K + static_cast<size_t>(c)] = w[c] / sum;
        }
    }
    return out;
}

Shares BidsDeformer::Impl::falloff_shares(const Outside& outside) const {
    const int nv = static_cast<int>(att_.size());
    const int nb = static_cast<int>(outside.rows.size());
    Shares s;
    s.own.resize(static_cast<size_t>(nb));
    s.field.resize(static_cast<size_t>(nb));
    s.blend_of.assign(static_cast<size_t>(nv), -1);
    s.on_surface.assign(static_cast<size_t>(nv), 1);
    for (int b = 0; b < nb; ++b) {
        const int i = outside.rows[static_cast<size_t>(b)];
        const double w = std::clamp(att_[static_cast<size_t>(i)].weight, 0.0, 1.0);
        const double f = outside.follow[static_cast<size_t>(b)];
        s.own[static_cast<size_t>(b)] = w * f;
        s.field[static_cast<size_t>(b)] = w * (1 - f);
        s.blend_of[static_cast<size_t>(i)] = b;
        if (!(s.own[static_cast<size_t>(b)] > 0)) s.on_surface[static_cast<size_t>(i)] = 0;
    }
    return s;
}

std::vector<double> BidsDeformer::Impl::row_costs(const Outside& outside, const Shares& shares) const {
    // Prefix sums of the estimated cost of each row: a surface point, a copy, a fall-off
    // blend and its field terms.
    const int nv = static_cast<int>(att_.size());
    std::vector<double> prefix(static_cast<size_t>(nv) + 1, 0.0);
    for (int i = 0; i < nv; ++i) {
        const int b = shares.blend_of[static_cast<size_t>(i)];
        double c = shares.on_surface[static_cast<size_t>(i)] ? 3.0 : 0.0;
        c += b < 0 ? 1.0 : 2.0 + 0.6 * field_count(outside, shares, b);
        prefix[static_cast<size_t>(i) + 1] = prefix[static_cast<size_t>(i)] + c;
    }
    return prefix;
}

void BidsDeformer::Impl::store_falloff_rows(const Outside& outside, const Shares& shares) {
    // The fall-off rows' fixed data (their block terms come with the blocks).
    const int nb = static_cast<int>(outside.rows.size());
    blend_ = outside.rows;
    blend_rest_.resize(static_cast<size_t>(nb));
    own_share_ = shares.own;
    own_slot_.assign(static_cast<size_t>(nb), -1);
    field_begin_.assign(static_cast<size_t>(nb) + 1, 0);
    for (int b = 0; b < nb; ++b) {
        const int i = blend_[static_cast<size_t>(b)];
        blend_rest_[static_cast<size_t>(b)] = Quad{{V_rest_(i, 0), V_rest_(i, 1), V_rest_(i, 2), 0}};
        field_begin_[static_cast<size_t>(b) + 1] = field_begin_[static_cast<size_t>(b)] + field_count(outside, shares, b);
    }
    field_anchor_.assign(static_cast<size_t>(field_begin_.back()), 0);
    field_w_.assign(static_cast<size_t>(field_begin_.back()), 0.0);
}

int BidsDeformer::Impl::block_count() const {
    // One block per thread, each of at least 256 rows.
#ifdef _OPENMP
    const int team = threads_ > 0 ? threads_ : omp_get_max_threads();
#else
    const int team = 1;
#endif
    return std::clamp(team, 1, std::max(1, static_cast<int>(att_.size()) / 256));
}

void BidsDeformer::Impl::build_blocks(const std::vector<double>& prefix, int nblocks, const Outside& outside,
                                      const Shares& shares) {
    // Equal shares of the row costs (prefix sums), edges on whole cache lines (8 rows).
    const int nv = static_cast<int>(att_.size());
    const int P = surface_.patch_count();
    std::vector<int> edges(static_cast<size_t>(nblocks) + 1, nv);
    edges[0] = 0;
    for (int k = 1; k < nblocks; ++k) {
        const double target = prefix.back() * k / nblocks;
        int i = static_cast<int>(std::lower_bound(prefix.begin(), prefix.end(), target) - prefix.begin());
        edges[static_cast<size_t>(k)] = std::clamp((i + 4) / 8 * 8, edges[static_cast<size_t>(k) - 1], nv);
    }
    blocks_.clear();
    blocks_.resize(static_cast<size_t>(nblocks));
    std::vector<int> slot(static_cast<size_t>(nv), -1), anchor_of(static_cast<size_t>(nv), -1);
    for (int k = 0; k < nblocks; ++k) {
        Block& B = blocks_[static_cast<size_t>(k)];
        B.r0 = edges[static_cast<size_t>(k)];
        B.r1 = edges[static_cast<size_t>(k) + 1];
        layout_block(B, outside, shares, slot, anchor_of);
    }
    for (int k = 0; k < nblocks; ++k) {
        Block& B = blocks_[static_cast<size_t>(k)];
        for (int p = 0; p < P; ++p)
            if (B.patch_begin[2 * static_cast<size_t>(p) + 2] > B.patch_begin[2 * static_cast<size_t>(p)]) B.patches.push_back(p);
        B.eval.resize(static_cast<size_t>(P));
        if (k > 0) B.surface = std::make_unique<BezierSurface>(surface_);
    }
}

void BidsDeformer::Impl::layout_block(Block& B, const Outside& outside, const Shares& shares, std::vector<int>& slot,
                                      std::vector<int>& anchor_of) {
    // slot, anchor_of: per mesh row, −1 on entry and on return (scratch shared by the blocks).
    constexpr int K = kShepardNeighbours;
    B.b0 = static_cast<int>(std::lower_bound(blend_.begin(), blend_.end(), B.r0) - blend_.begin());
    B.b1 = static_cast<int>(std::lower_bound(blend_.begin(), blend_.end(), B.r1) - blend_.begin());
    // Its field anchors, and the surface points to evaluate: its own rows' and the anchors'.
    std::vector<int> anchors, points;
    for (int b = B.b0; b < B.b1; ++b)
        for (int c = 0; c < K; ++c) {
            const size_t e = static_cast<size_t>(b) * K + static_cast<size_t>(c);
            const int j = outside.nbr[e];
            if (j < 0 || !(shares.field[static_cast<size_t>(b)] * outside.nw[e] > 0) || anchor_of[static_cast<size_t>(j)] >= 0) continue;
            anchor_of[static_cast<size_t>(j)] = 0;  // seen
            anchors.push_back(j);
        }
    for (int i = B.r0; i < B.r1; ++i)
        if (shares.on_surface[static_cast<size_t>(i)]) points.push_back(i);
    for (int j : anchors)
        if (j < B.r0 || j >= B.r1) points.push_back(j);
    sort_block_points(B, points, slot);
    B.gather_slot.resize(static_cast<size_t>(B.r1 - B.r0));
    for (int i = B.r0; i < B.r1; ++i)
        B.gather_slot[static_cast<size_t>(i - B.r0)] = shares.blend_of[static_cast<size_t>(i)] >= 0 ? -1 : slot[static_cast<size_t>(i)];
    place_block_anchors(B, anchors, slot, anchor_of);
    block_falloff_terms(B, outside, shares, slot, anchor_of);
    for (int j : anchors) anchor_of[static_cast<size_t>(j)] = -1;
    for (int i : points) slot[static_cast<size_t>(i)] = -1;
}

void BidsDeformer::Impl::sort_block_points(Block& B, const std::vector<int>& points, std::vector<int>& slot) const {
    // Sorted by patch and, within a patch, those on the surface first: their tangential
    // offset is the projection's residual (≤ 1e-9 mm, dropped), so they need only the normal.
    const int P = surface_.patch_count();
    auto bucket = [&](int i) {
        const SurfaceAttachment& a = att_[static_cast<size_t>(i)];
        return 2 * a.patch + (std::hypot(a.offset.x(), a.offset.y()) > 1e-9 ? 1 : 0);
    };
    B.patch_begin.assign(2 * static_cast<size_t>(P) + 1, 0);
    for (int i : points) ++B.patch_begin[static_cast<size_t>(bucket(i)) + 1];
    for (int p = 0; p < 2 * P; ++p) B.patch_begin[static_cast<size_t>(p) + 1] += B.patch_begin[static_cast<size_t>(p)];
    std::vector<int> fill(B.patch_begin.begin(), B.patch_begin.end() - 1);
    const size_t ns = points.size();
    for (auto* v : {&B.su, &B.sv, &B.so1, &B.so2, &B.so3, &B.sx, &B.sy, &B.sz}) v->assign(std::max<size_t>(ns, 1), 0.0);
    for (int i : points) {
        const SurfaceAttachment& a = att_[static_cast<size_t>(i)];
        const size_t e = static_cast<size_t>(fill[static_cast<size_t>(bucket(i))]++);
        B.su[e] = a.u;
        B.sv[e] = a.v;
        B.so1[e] = a.offset.x();
        B.so2[e] = a.offset.y();
        B.so3[e] = a.offset.z();
        slot[static_cast<size_t>(i)] = static_cast<int>(e);
    }
}

void BidsDeformer::Impl::place_block_anchors(Block& B, std::vector<int>& anchors, const std::vector<int>& slot,
                                             std::vector<int>& anchor_of) const {
    // Anchors in sorted (= patch) order, so each patch displaces its own right after evaluating them.
    const int P = surface_.patch_count();
    std::sort(anchors.begin(), anchors.end(),
              [&](int x, int y) { return slot[static_cast<size_t>(x)] < slot[static_cast<size_t>(y)]; });
    const int na = static_cast<int>(anchors.size());
    B.anchor_slot.resize(static_cast<size_t>(na));
    B.anchor_rest.assign(static_cast<size_t>(std::max(na, 1)), Quad{{0, 0, 0, 0}});
    B.anchor_disp.assign(static_cast<size_t>(std::max(na, 1)), Quad{{0, 0, 0, 0}});
    B.anchor_begin.assign(static_cast<size_t>(P) + 1, 0);
    for (int s = 0; s < na; ++s) {
        const int j = anchors[static_cast<size_t>(s)];
        anchor_of[static_cast<size_t>(j)] = s;
        B.anchor_slot[static_cast<size_t>(s)] = slot[static_cast<size_t>(j)];
        B.anchor_rest[static_cast<size_t>(s)] = Quad{{V_rest_(j, 0), V_rest_(j, 1), V_rest_(j, 2), 0}};
        ++B.anchor_begin[static_cast<size_t>(att_[static_cast<size_t>(j)].patch) + 1];
    }
    for (int p = 0; p < P; ++p) B.anchor_begin[static_cast<size_t>(p) + 1] += B.anchor_begin[static_cast<size_t>(p)];
}

void BidsDeformer::Impl::block_falloff_terms(const Block& B, const Outside& outside, const Shares& shares,
                                             const std::vector<int>& slot, const std::vector<int>& anchor_of) {
    // The block's fall-off rows: own point and field in block terms.
    constexpr int K = kShepardNeighbours;
    for (int b = B.b0; b < B.b1; ++b) {
        const int i = blend_[static_cast<size_t>(b)];
        if (shares.own[static_cast<size_t>(b)] > 0) own_slot_[static_cast<size_t>(b)] = slot[static_cast<size_t>(i)];
        int e = field_begin_[static_cast<size_t>(b)];
        for (int c = 0; c < K; ++c) {
            const size_t q = static_cast<size_t>(b) * K + static_cast<size_t>(c);
            const int j = outside.nbr[q];
            const double w = shares.field[static_cast<size_t>(b)] * outside.nw[q];
            if (j < 0 || !(w > 0)) continue;
            field_anchor_[static_cast<size_t>(e)] = anchor_of[static_cast<size_t>(j)];
            field_w_[static_cast<size_t>(e)] = w;
            ++e;
        }
    }
}

void BidsDeformer::Impl::calibrate(const std::vector<double>& prefix, int nblocks, const Outside& outside,
                                   const Shares& shares) {
    // The cost model is rough and the real costs depend on the machine: time each block
    // on the rest pose, scale its rows' costs by measured / modelled, and split again.
    const std::vector<double> modelled = block_times(4);
    std::vector<double> scaled(prefix.size(), 0.0);
    for (int k = 0; k < nblocks; ++k) {
        const Block& B = blocks_[static_cast<size_t>(k)];
        const double model = prefix[static_cast<size_t>(B.r1)] - prefix[static_cast<size_t>(B.r0)];
        const double f = model > 0 && modelled[static_cast<size_t>(k)] > 0 ? modelled[static_cast<size_t>(k)] / model : 1.0;
        for (int i = B.r0; i < B.r1; ++i)
            scaled[static_cast<size_t>(i) + 1] = scaled[static_cast<size_t>(i)] + f * (prefix[static_cast<size_t>(i) + 1] - prefix[static_cast<size_t>(i)]);
    }
    build_blocks(scaled, nblocks, outside, shares);
}

std::vector<double> BidsDeformer::Impl::block_times(int frames) {
    // One thread, block after block, on the rest pose (current_ at set-up; the rigid motion
    // of the identity frame): the least time of `frames` runs each, ns.
    alignas(32) const double Rt[16] = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 0};
    Eigen::MatrixX3d V(V_rest_.rows(), 3);
    std::vector<double> best(blocks_.size(), INFINITY);
    for (int f = 0; f < frames; ++f)
        for (size_t k = 0; k < blocks_.size(); ++k) {
            const auto t0 = std::chrono::steady_clock::now();
            run_block(blocks_[k], Rt, V.data(), V.rows());
            best[k] = std::min(best[k], std::chrono::duration<double, std::nano>(std::chrono::steady_clock::now() - t0).count());
        }
    return best;
}

// ---- per frame ------------------------------------------------------------------------

void BidsDeformer::Impl::fill_eval_nets(const BezierSurface& surface, Block& B) noexcept {
    // Per-patch evaluation nets: the points and the two derivative difference nets, so a
    // vertex needs only 22 weighted sums.
    static constexpr int I[6] = {2, 1, 1, 0, 0, 0}, J[6] = {0, 1, 0, 2, 1, 0};
    for (const int p : B.patches) {
        const double* b = surface.net(p).data();  // column-major 10 × 3
        double* e = B.eval[static_cast<size_t>(p)].data();  // column-major 22 × 3
        for (int c = 0; c < 3; ++c) {
            const double* bc = b + 10 * c;
            double* ec = e + 22 * c;
            for (int r = 0; r < 10; ++r) ec[r] = bc[r];
            for (int k = 0; k < 6; ++k) {
                const double base = bc[net_index(I[k] + 1, J[k])];
                ec[10 + k] = 3 * (bc[net_index(I[k], J[k] + 1)] - base);
                ec[16 + k] = 3 * (bc[net_index(I[k], J[k])] - base);
            }
        }
    }
}

void BidsDeformer::Impl::deform(const Positions& markers, const std::vector<SampleState>& state,
                                Eigen::MatrixX3d& V_out) noexcept {
    hold_invalid(markers, state, current_);
    Eigen::Matrix3d R;
    Eigen::Vector3d tr;
    rigid_fit(rest_, current_, rigid_weight_, &R, &tr);
    alignas(32) double Rt[16];  // R's columns and t, four doubles each
    for (int c = 0; c < 3; ++c) {
        for (int r = 0; r < 3; ++r) Rt[4 * c + r] = R(r, c);
        Rt[4 * c + 3] = 0;
    }
    for (int r = 0; r < 3; ++r) Rt[12 + r] = tr[r];
    Rt[15] = 0;
    double* out = V_out.data();
    const Eigen::Index lo = V_out.rows();
    const int nblocks = static_cast<int>(blocks_.size());
    // One block per thread (the same one every frame, so its data stay in that core's cache).
#ifdef _OPENMP
    if (nblocks > 1) {
#pragma omp parallel num_threads(nblocks)
        {
            // With fewer threads than asked for, each takes several blocks (they are disjoint).
            for (int k = omp_get_thread_num(); k < nblocks; k += omp_get_num_threads())
                run_block(blocks_[static_cast<size_t>(k)], Rt, out, lo);
        }
        return;
    }
#endif
    for (Block& B : blocks_) run_block(B, Rt, out, lo);
}

void BidsDeformer::Impl::run_block(Block& B, const double* Rt, double* out, Eigen::Index lo) noexcept {
    // The block's own copy of the moved surface (the first block's is surface_), so nothing
    // written this frame crosses to another core.
    BezierSurface& surface = B.surface ? *B.surface : surface_;
    surface.update(current_);
    fill_eval_nets(surface, B);
    const Eigen::Matrix<double, 22, 3>* nets = B.eval.data();
    const int* begin = B.patch_begin.data();
    const int* abegin = B.anchor_begin.data();
    const int* aslot = B.anchor_slot.data();
    const double* arest = B.anchor_rest.data()->v;
    double* adisp = B.anchor_disp.data()->v;
    double *sx = B.sx.data(), *sy = B.sy.data(), *sz = B.sz.data();
    // Each patch with points in the block: its surface points, then its anchors' displacements.
    for (const int p : B.patches) {
        reconstruct_normal(nets[p].data(), begin[2 * p], begin[2 * p + 1], B.su.data(), B.sv.data(), B.so3.data(), sx,
                           sy, sz);
        reconstruct_frame(nets[p].data(), begin[2 * p + 1], begin[2 * p + 2], B.su.data(), B.sv.data(), B.so1.data(),
                          B.so2.data(), B.so3.data(), sx, sy, sz);
        for (int s = abegin[p]; s < abegin[p + 1]; ++s) {
            const int k = aslot[s];
            const double* q = arest + 4 * s;
            double* d = adisp + 4 * s;
            const double dx = sx[k] - (Rt[0] * q[0] + Rt[4] * q[1] + Rt[8] * q[2] + Rt[12]);
            const double dy = sy[k] - (Rt[1] * q[0] + Rt[5] * q[1] + Rt[9] * q[2] + Rt[13]);
            const double dz = sz[k] - (Rt[2] * q[0] + Rt[6] * q[1] + Rt[10] * q[2] + Rt[14]);
            const bool ok = std::isfinite(dx) && std::isfinite(dy) && std::isfinite(dz);
            d[0] = ok ? dx : 0.0;
            d[1] = ok ? dy : 0.0;
            d[2] = ok ? dz : 0.0;
        }
    }
    // The block's inside rows into mesh order, then its fall-off rows.
    const double* vr = V_rest_.data();
    const Eigen::Index ld = V_rest_.rows();
    const int* gslot = B.gather_slot.data();
    for (int i = B.r0; i < B.r1; ++i) {
        const int k = gslot[i - B.r0];
        if (k < 0) continue;  // a fall-off row: written below
        const double x = sx[k], y = sy[k], z = sz[k];
        const bool ok = std::isfinite(x) && std::isfinite(y) && std::isfinite(z);  // never NaN out
        out[i] = ok ? x : vr[i];
        out[i + lo] = ok ? y : vr[i + ld];
        out[i + 2 * lo] = ok ? z : vr[i + 2 * ld];
    }
    falloff_rows(Rt, B.b0, B.b1, blend_.data(), blend_rest_.data()->v, own_share_.data(), own_slot_.data(),
                 field_begin_.data(), field_anchor_.data(), field_w_.data(), adisp, sx, sy, sz, out, lo);
}

// ---- the public face ------------------------------------------------------------------

BidsDeformer::BidsDeformer(const Mesh& neutral, const ControlTriangulation& t, const Positions& rest,
                           const DeformOptions& options, const MarkerLayout* layout)
    : impl_(std::make_unique<Impl>(neutral, t, rest, options, layout)) {}

BidsDeformer::~BidsDeformer() = default;

void BidsDeformer::deform(const Positions& markers, const std::vector<SampleState>& state,
                          Eigen::MatrixX3d& V_out) noexcept {
    impl_->deform(markers, state, V_out);
}

int BidsDeformer::vertex_count() const { return static_cast<int>(impl_->att_.size()); }
int BidsDeformer::marker_count() const { return static_cast<int>(impl_->rest_.rows()); }
Eigen::MatrixX3i BidsDeformer::control_triangles() const { return impl_->surface_.triangulation().triangles; }
const BezierSurface& BidsDeformer::surface() const { return impl_->surface_; }
const std::vector<SurfaceAttachment>& BidsDeformer::attachments() const { return impl_->att_; }

std::vector<SurfacePatch> BidsDeformer::control_surface() const {
    const BezierSurface& surface = impl_->surface_;
    std::vector<SurfacePatch> out(static_cast<size_t>(surface.patch_count()));
    for (int p = 0; p < surface.patch_count(); ++p) {
        SurfacePatch& s = out[static_cast<size_t>(p)];
        s.macro_triangle = p / 3;
        s.sub_patch = p % 3;
        const Eigen::Vector3i m = surface.macro_markers(p);
        s.macro_markers = {m[0], m[1], m[2]};
        s.control = surface.net(p);
    }
    return out;
}

}  // namespace mofrag::deform
