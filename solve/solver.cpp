#include "solve/solver.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string_view>
#include <utility>

#include "core/error.h"

namespace mofrag::solve {

namespace {

int shape(std::string_view name) { return *arkit_shape_index(name); }

// Shapes that undo each other: both active at once is a fight between them, not a face.
std::vector<std::pair<int, int>> opposite_pairs() {
    std::vector<std::pair<int, int>> p;
    auto add = [&](std::string_view a, std::string_view b) { p.emplace_back(shape(a), shape(b)); };
    add("JawLeft", "JawRight");
    add("MouthLeft", "MouthRight");
    add("JawOpen", "MouthClose");
    for (std::string_view s : {"Left", "Right"}) {
        const std::string side(s);
        add("MouthSmile" + side, "MouthFrown" + side);
        add("BrowDown" + side, "BrowOuterUp" + side);
        add("BrowDown" + side, "BrowInnerUp");
        add("EyeBlink" + side, "EyeWide" + side);
        add("EyeLookIn" + side, "EyeLookOut" + side);
        add("EyeLookUp" + side, "EyeLookDown" + side);
    }
    return p;
}

// Left/Right pairs of ARKit shapes.
std::vector<std::pair<int, int>> side_pairs() {
    std::vector<std::pair<int, int>> p;
    for (int i = 0; i < kArkitShapeCount; ++i) {
        const std::string_view n = kArkitShapeNames[static_cast<size_t>(i)];
        if (n.size() > 4 && n.substr(n.size() - 4) == "Left")
            if (auto j = arkit_shape_index(std::string(n.substr(0, n.size() - 4)) + "Right")) p.emplace_back(i, *j);
    }
    return p;
}

}  // namespace

Eigen::Matrix3d head_axes(char up_axis) {
    Eigen::Matrix3d A;
    switch (up_axis) {
        case 'z': A << 1, 0, 0, 0, 0, -1, 0, 1, 0; break;   // lateral x, up z, front −y
        case 'x': A << 0, 1, 0, 0, 0, 1, 1, 0, 0; break;    // lateral z, up x, front y
        default: A.setIdentity(); break;                    // lateral x, up y, front z
    }
    return A;
}

HeadMotion head_motion(const Eigen::Isometry3d& rest, const Eigen::Isometry3d& pose, const Eigen::Matrix3d& axes) noexcept {
    HeadMotion m;
    const Eigen::Matrix3d R0 = rest.linear();
    // Rotation from the rest head to this frame's head, in the rest head's own axes.
    const Eigen::Matrix3d M = axes.transpose() * (R0.transpose() * pose.linear()) * axes;
    // M = Ry(yaw) Rx(pitch) Rz(roll): M(1,2) = −sin(pitch), M(0,2)/M(2,2) = tan(yaw),
    // M(1,0)/M(1,1) = tan(roll).
    m.ypr_rad.x() = std::atan2(M(0, 2), M(2, 2));
    m.ypr_rad.y() = std::asin(std::clamp(-M(1, 2), -1.0, 1.0));
    m.ypr_rad.z() = std::atan2(M(1, 0), M(1, 1));
    m.translation_mm = axes.transpose() * (R0.transpose() * (pose.translation() - rest.translation()));
    return m;
}

bool SolverOptions::valid(std::string* why) const {
    auto fail = [&](const std::string& m) {
        if (why) *why = m;
        return false;
    };
    for (const auto& [v, name] : {std::pair{temporal_mm2, "temporal"}, std::pair{ridge_mm2, "ridge"},
                                  std::pair{symmetry_mm2, "symmetry"}, std::pair{opposition_mm2, "opposition"},
                                  std::pair{support_mm, "support"}})
        if (!(v >= 0) || !std::isfinite(v)) return fail(std::string("solver: ") + name + " must be a finite value ≥ 0");
    if (!(temporal_mm2 + ridge_mm2 > 0)) return fail("solver: temporal or ridge must be positive (the fit needs a definite problem)");
    if (!(std::abs(axes.determinant() - 1) < 1e-6)) return fail("solver: head axes must be a rotation");
    return qp.valid(why);
}

Solver::Solver(const Rig& rig, const deform::FaceBinding& binding, const MarkerLayout& layout,
               const SolverOptions& options)
    : options_(options), warp_(binding.warp) {
    std::string why;
    if (!options.valid(&why)) throw UsageError(why);
    if (!binding.mesh) throw UsageError("solve: the binding has no mesh");
    const int nv = rig.neutral.vertex_count();
    if (binding.mesh->vertex_count() != nv)
        throw UsageError("solve: the rig's neutral has " + std::to_string(nv) + " vertices, the binding's mesh (" +
                         binding.name + ") " + std::to_string(binding.mesh->vertex_count()) +
                         ": bind the rig's neutral mesh");
    const int M = binding.face.size();
    rest_ = binding.rest;
    rows_.assign(static_cast<size_t>(M), -1);
    std::vector<int> vertex(static_cast<size_t>(M), -1);
    for (int k = 0; k < M; ++k) {
        const MarkerInfo& m = binding.face[k];
        if (auto r = layout.index_of(m.name)) {
            rows_[static_cast<size_t>(k)] = *r;
            ++matched_;
        }
        if (m.vertex && *m.vertex >= 0 && *m.vertex < nv) {
            vertex[static_cast<size_t>(k)] = *m.vertex;
        } else {  // no vertex named: the one nearest the marker's rest position
            Eigen::Index best = 0;
            (rig.neutral.V.rowwise() - rest_.row(k)).rowwise().squaredNorm().minCoeff(&best);
            vertex[static_cast<size_t>(k)] = static_cast<int>(best);
        }
    }
    if (matched_ < 3)
        throw UsageError("solve: the source shares " + std::to_string(matched_) + " of the binding's " +
                         std::to_string(M) + " skin markers (at least 3 are needed)");
    // Shapes with support on the matched markers.
    for (int s = 0; s < kArkitShapeCount; ++s) {
        if (!rig.has(s)) continue;
        double most = 0;
        for (int k = 0; k < M; ++k)
            if (rows_[static_cast<size_t>(k)] >= 0)
                most = std::max(most, rig.delta[static_cast<size_t>(s)].row(vertex[static_cast<size_t>(k)]).norm());
        if (most >= options.support_mm) active_.push_back(s);
    }
    if (active_.empty())
        throw UsageError("solve: no shape of the rig moves a marker by " + std::to_string(options.support_mm) + " mm");
    const int S = static_cast<int>(active_.size());
    const int R = options.rigid_residual ? 6 : 0;
    B_ = Eigen::MatrixXd::Zero(3 * M, S + R);
    for (int k = 0; k < M; ++k) {
        if (rows_[static_cast<size_t>(k)] < 0) continue;  // never seen: no part in the fit
        for (int j = 0; j < S; ++j)
            B_.block(3 * k, j, 3, 1) = rig.delta[static_cast<size_t>(active_[static_cast<size_t>(j)])]
                                           .row(vertex[static_cast<size_t>(k)])
                                           .transpose();
    }
    if (R > 0) {
        // Rigid modes about the matched markers' centroid: translations in mm, rotations
        // scaled by the markers' RMS radius so a unit moves a typical marker by about 1 mm.
        Eigen::Vector3d centre = Eigen::Vector3d::Zero();
        for (int k = 0; k < M; ++k)
            if (rows_[static_cast<size_t>(k)] >= 0) centre += rest_.row(k).transpose();
        centre /= matched_;
        double r2 = 0;
        for (int k = 0; k < M; ++k)
            if (rows_[static_cast<size_t>(k)] >= 0) r2 += (rest_.row(k).transpose() - centre).squaredNorm();
        const double radius = std::max(std::sqrt(r2 / matched_), 1.0);
        for (int k = 0; k < M; ++k) {
            if (rows_[static_cast<size_t>(k)] < 0) continue;
            const Eigen::Vector3d r = (rest_.row(k).transpose() - centre) / radius;
            for (int a = 0; a < 3; ++a) {
                B_(3 * k + a, S + a) = 1;
                B_.block(3 * k, S + 3 + a, 3, 1) = Eigen::Vector3d::Unit(a).cross(r);
            }
        }
    }
    Q_ = B_.transpose() * B_;
    Q_.diagonal().head(S).array() += options.temporal_mm2 + options.ridge_mm2;
    Q_.diagonal().tail(R).array() += options.ridge_mm2;
    std::vector<int> col(kArkitShapeCount, -1);
    for (int j = 0; j < S; ++j) col[static_cast<size_t>(active_[static_cast<size_t>(j)])] = j;
    for (const auto& [a, b] : side_pairs()) {
        const int i = col[static_cast<size_t>(a)], j = col[static_cast<size_t>(b)];
        if (i < 0 || j < 0) continue;
        Q_(i, i) += options.symmetry_mm2;
        Q_(j, j) += options.symmetry_mm2;
        Q_(i, j) -= options.symmetry_mm2;
        Q_(j, i) -= options.symmetry_mm2;
    }
    for (const auto& [a, b] : opposite_pairs()) {
        const int i = col[static_cast<size_t>(a)], j = col[static_cast<size_t>(b)];
        if (i < 0 || j < 0) continue;
        Q_(i, j) += 0.5 * options.opposition_mm2;
        Q_(j, i) += 0.5 * options.opposition_mm2;
    }
    Qf_ = Q_;
    c_ = Eigen::VectorXd::Zero(S + R);
    w_ = Eigen::VectorXd::Zero(S + R);
    prev_ = Eigen::VectorXd::Zero(S + R);
    lo_ = Eigen::VectorXd::Zero(S + R);
    hi_ = Eigen::VectorXd::Ones(S + R);
    lo_.tail(R).setConstant(-std::numeric_limits<double>::infinity());
    hi_.tail(R).setConstant(std::numeric_limits<double>::infinity());
    ws_.resize(S + R);
    seen_.assign(static_cast<size_t>(M), 0);
}

void Solver::set_rest(const Eigen::Isometry3d& rest) noexcept {
    rest_pose_ = rest;
    has_rest_ = rest_set_ = true;
}

void Solver::reset() noexcept {
    prev_.setZero();
    if (!rest_set_) has_rest_ = false;
}

void Solver::solve(const MarkerFrame& head, const Eigen::Isometry3d& pose, FaceWeights* out) noexcept {
    out->frame = head.index;
    out->time_s = head.source_time_s;
    if (!has_rest_) {
        rest_pose_ = pose;
        has_rest_ = true;
    }
    const HeadMotion hm = head_motion(rest_pose_, pose, options_.axes);
    out->head_ypr_rad = hm.ypr_rad;
    out->head_translation_mm = hm.translation_mm;
    const int M = static_cast<int>(rows_.size());
    const int S = static_cast<int>(active_.size());
    const int N = static_cast<int>(c_.size());  // shapes, then the rigid modes
    c_.head(S) = options_.temporal_mm2 * prev_.head(S);
    c_.tail(N - S).setZero();
    int placed = 0;
    bool any_missing = false;
    for (int k = 0; k < M; ++k) {
        const int r = rows_[static_cast<size_t>(k)];
        const bool ok = r >= 0 && r < head.size() && head.valid(r);
        seen_[static_cast<size_t>(k)] = ok ? 1 : 0;
        if (!ok) {
            any_missing |= r >= 0;
            continue;
        }
        Eigen::Vector3d x = head.P.row(r).transpose();
        if (warp_) x = warp_->apply(x);
        const Eigen::Vector3d d = x - rest_.row(k).transpose();
        c_.noalias() += B_.middleRows(3 * k, 3).transpose() * d;
        ++placed;
    }
    if (placed < 3) {
        for (int s = 0; s < kArkitShapeCount; ++s) out->shapes[static_cast<size_t>(s)] = 0;
        for (int j = 0; j < S; ++j)
            out->shapes[static_cast<size_t>(active_[static_cast<size_t>(j)])] = static_cast<float>(prev_[j]);
        out->valid = false;
        return;
    }
    const Eigen::MatrixXd* Q = &Q_;
    if (any_missing) {
        // The normal matrix without the markers this frame lacks: B_kᵀB_k off for each.
        Qf_ = Q_;
        for (int k = 0; k < M; ++k) {
            if (seen_[static_cast<size_t>(k)] || rows_[static_cast<size_t>(k)] < 0) continue;
            for (int a = 0; a < N; ++a)
                for (int b = 0; b < N; ++b)
                    Qf_(a, b) -= B_(3 * k, a) * B_(3 * k, b) + B_(3 * k + 1, a) * B_(3 * k + 1, b) +
                                 B_(3 * k + 2, a) * B_(3 * k + 2, b);
        }
        Q = &Qf_;
    }
    w_ = prev_;
    last_ = box_qp(*Q, c_, lo_, hi_, w_, ws_, options_.qp);
    prev_ = w_;
    for (int s = 0; s < kArkitShapeCount; ++s) out->shapes[static_cast<size_t>(s)] = 0;
    for (int j = 0; j < S; ++j) out->shapes[static_cast<size_t>(active_[static_cast<size_t>(j)])] = static_cast<float>(w_[j]);
    out->valid = true;
}

}  // namespace mofrag::solve
