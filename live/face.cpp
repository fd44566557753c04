#include "live/face.h"

#include "core/error.h"

namespace mofrag::live {

Face::Face(std::shared_ptr<const deform::FaceBinding> binding, const MarkerLayout& layout, deform::Method method,
           const deform::DeformOptions& options)
    : binding_(std::move(binding)) {
    if (!binding_) throw UsageError("live: no face binding");
    const deform::FaceBinding& b = *binding_;
    for (int k = 0; k < b.face.size(); ++k) {
        const auto row = layout.index_of(b.face[k].name);
        rows_.push_back(row ? *row : -1);
        if (row) ++matched_;
    }
    if (matched_ < 3)
        throw UsageError("the source shares only " + std::to_string(matched_) + " marker names with the " + b.name +
                         " face (" + std::to_string(b.face.size()) + " markers)");
    deformer_ = deform::make_deformer(method, b, options);
    const Eigen::MatrixX3i T = deformer_->control_triangles();
    triangles_.resize(T.rows(), 3);
    Eigen::Index kept = 0;
    for (Eigen::Index t = 0; t < T.rows(); ++t) {
        int r[3];
        bool ok = true;
        for (int c = 0; c < 3; ++c) {
            const int m = T(t, c);
            r[c] = m >= 0 && m < static_cast<int>(rows_.size()) ? rows_[static_cast<size_t>(m)] : -1;
            ok = ok && r[c] >= 0;
        }
        if (ok) triangles_.row(kept++) << r[0], r[1], r[2];
    }
    triangles_.conservativeResize(kept, 3);
    P_ = b.rest;
    warped_ = b.rest;
    state_.assign(static_cast<size_t>(b.face.size()), SampleState::Measured);
    V_ = b.mesh->V;
}

void Face::drive(const MarkerFrame& head) noexcept {
    const int n = head.size();
    for (size_t k = 0; k < rows_.size(); ++k) {
        const int r = rows_[k];
        const auto e = static_cast<Eigen::Index>(k);
        if (r >= 0 && r < n && head.valid(r) && head.P.row(r).allFinite()) {
            P_.row(e) = head.P.row(r);
            state_[k] = head.state[static_cast<size_t>(r)];
        } else {
            state_[k] = SampleState::Occluded;  // the deformer holds its last position
        }
    }
    if (binding_->warp) {
        binding_->warp->apply(P_, warped_);
        deformer_->deform(warped_, state_, V_);
    } else {
        deformer_->deform(P_, state_, V_);
    }
}

}  // namespace mofrag::live
