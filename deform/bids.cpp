#include "deform/bids.h"

#include <Eigen/Geometry>
#include <cmath>

#include "deform/baselines.h"

#ifdef _OPENMP
#include <omp.h>
#endif

namespace mofrag::deform {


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
    packed_.resize(att_.size());
    for (size_t i = 0; i < att_.size(); ++i) {
        const SurfaceAttachment& a = att_[i];
        packed_[i] = {a.u, a.v, a.offset.x(), a.offset.y(), a.offset.z(), a.weight, a.patch};
    }
    eval_nets_.resize(static_cast<size_t>(surface_.patch_count()));
    rigid_markers_ = rigid_rows(layout, surface_.used_markers());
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
    const int nv = static_cast<int>(packed_.size());
    const Attach* att = packed_.data();
    const Eigen::Matrix<double, 22, 3>* nets = eval_nets_.data();
    const double* vr = V_rest_.data();
    const Eigen::Index ld = V_rest_.rows();
    double* out = V_out.data();
    const Eigen::Index lo = V_out.rows();
#ifdef _OPENMP
    const int nth = threads_ > 0 ? threads_ : omp_get_max_threads();
#pragma omp parallel for schedule(static) num_threads(nth)
#endif
    for (int i = 0; i < nv; ++i) {
        const Attach& a = att[i];
        const double* E = nets[a.patch].data();  // column-major 22 × 3
        const double l0 = 1 - a.u - a.v, l1 = a.u, l2 = a.v;
        const double w[10] = {l0 * l0 * l0,     3 * l0 * l0 * l1, 3 * l0 * l0 * l2, 3 * l0 * l1 * l1,
                              6 * l0 * l1 * l2, 3 * l0 * l2 * l2, l1 * l1 * l1,     3 * l1 * l1 * l2,
                              3 * l1 * l2 * l2, l2 * l2 * l2};
        const double q[6] = {l0 * l0, 2 * l0 * l1, 2 * l0 * l2, l1 * l1, 2 * l1 * l2, l2 * l2};
        double p[3], du[3], dv[3];
        for (int c = 0; c < 3; ++c) {
            const double* col = E + 22 * c;
            double s = 0, su = 0, sv = 0;
            for (int k = 0; k < 10; ++k) s += w[k] * col[k];
            for (int k = 0; k < 6; ++k) {
                su += q[k] * col[10 + k];
                sv += q[k] * col[16 + k];
            }
            p[c] = s;
            du[c] = su;
            dv[c] = sv;
        }
        double n[3] = {du[1] * dv[2] - du[2] * dv[1], du[2] * dv[0] - du[0] * dv[2], du[0] * dv[1] - du[1] * dv[0]};
        const double nl = std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
        const double ul = std::sqrt(du[0] * du[0] + du[1] * du[1] + du[2] * du[2]);
        const double in = nl > 0 ? 1 / nl : 0, iu = ul > 0 ? 1 / ul : 0;
        for (int c = 0; c < 3; ++c) {
            n[c] *= in;
            du[c] *= iu;
        }
        const double e2[3] = {n[1] * du[2] - n[2] * du[1], n[2] * du[0] - n[0] * du[2], n[0] * du[1] - n[1] * du[0]};
        double x[3];
        for (int c = 0; c < 3; ++c) x[c] = p[c] + a.o1 * du[c] + a.o2 * e2[c] + a.o3 * n[c];
        if (a.w < 1) {
            const double r0 = vr[i], r1 = vr[i + ld], r2 = vr[i + 2 * ld];
            for (int c = 0; c < 3; ++c) {
                const double rigid = R(c, 0) * r0 + R(c, 1) * r1 + R(c, 2) * r2 + tr[c];
                x[c] = a.w * x[c] + (1 - a.w) * rigid;
            }
        }
        for (int c = 0; c < 3; ++c) out[i + c * lo] = std::isfinite(x[c]) ? x[c] : vr[i + c * ld];
    }
}

}  // namespace mofrag::deform
