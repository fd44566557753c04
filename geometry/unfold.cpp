#include "geometry/unfold.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <utility>

namespace mofrag::geometry {

namespace {

constexpr int kUnfoldSteps = 100;
constexpr double kFullUnfoldDepth = 0.5;  // −cos of the turn: 120° and more is relaxed fully

// The deformer's smoothstep (deform/projection.h), which this module cannot see: 0 below a,
// 1 above b, 3t² − 2t³ between.
double smoothstep(double a, double b, double x) {
    const double t = x <= a ? 0.0 : x >= b ? 1.0 : (x - a) / (b - a);
    return t * t * (3 - 2 * t);
}

}  // namespace

Unfolder::Unfolder(const Eigen::MatrixX3d& rest, const Eigen::MatrixX3i& F, std::vector<char> movable)
    : rest_(&rest), F_(&F), movable_(std::move(movable)) {
    const int nv = static_cast<int>(rest.rows());
    movable_.resize(static_cast<size_t>(nv), 0);
    rest_normals_.resize(F.rows(), 3);
    for (Eigen::Index t = 0; t < F.rows(); ++t) {
        const Eigen::Vector3d a = rest.row(F(t, 0)), b = rest.row(F(t, 1)), c = rest.row(F(t, 2));
        rest_normals_.row(t) = (b - a).cross(c - a).transpose();
    }
    adj_ = vertex_adjacency(nv, F);
    tris_ = vertex_faces(nv, F);
    // Only triangles with a corner that may move are worth checking.
    for (Eigen::Index t = 0; t < F.rows(); ++t)
        if (movable_[static_cast<size_t>(F(t, 0))] || movable_[static_cast<size_t>(F(t, 1))] ||
            movable_[static_cast<size_t>(F(t, 2))])
            check_tris_.push_back(static_cast<int>(t));
    in_region_.assign(static_cast<size_t>(nv), 0);
    region_.reserve(static_cast<size_t>(nv));
    piece_.reserve(static_cast<size_t>(nv));
    taken_.assign(static_cast<size_t>(nv), 0);
    V_before_ = rest;
}

double Unfolder::turn_depth(int t) const noexcept {
    const Eigen::MatrixX3i& F = *F_;
    const Eigen::MatrixX3d& V = *V_;
    const Eigen::Vector3d a = V.row(F(t, 0)), b = V.row(F(t, 1)), c = V.row(F(t, 2));
    const Eigen::Vector3d n = (b - a).cross(c - a), n0 = rot_ * rest_normals_.row(t).transpose();
    const double l = n.norm() * n0.norm();
    return l > 0 ? std::max(0.0, -n.dot(n0) / l) : 0.0;
}

bool Unfolder::turned(int t) const noexcept {
    const Eigen::MatrixX3i& F = *F_;
    const Eigen::MatrixX3d& V = *V_;
    const Eigen::Vector3d a = V.row(F(t, 0)), b = V.row(F(t, 1)), c = V.row(F(t, 2));
    return (b - a).cross(c - a).dot(rot_ * rest_normals_.row(t).transpose()) < 0;
}

int Unfolder::count_turned(const std::vector<int>& vertices) const noexcept {
    const Eigen::MatrixX3i& F = *F_;
    int n = 0;
    for (int v : vertices)
        for (int i = tris_.begin(v); i < tris_.end(v); ++i) {
            const int t = tris_.items[static_cast<size_t>(i)];
            // Each triangle once: from its first corner in the region.
            int first = -1;
            for (int k = 0; k < 3 && first < 0; ++k)
                if (in_region_[static_cast<size_t>(F(t, k))]) first = F(t, k);
            if (first == v && turned(t)) ++n;
        }
    return n;
}

void Unfolder::grow(std::vector<int>& vertices) noexcept {
    const size_t n = vertices.size();
    for (size_t i = 0; i < n; ++i) {
        const int v = vertices[i];
        for (int j = adj_.begin(v); j < adj_.end(v); ++j) {
            const int u = adj_.items[static_cast<size_t>(j)];
            if (!in_region_[static_cast<size_t>(u)] && movable_[static_cast<size_t>(u)]) {
                in_region_[static_cast<size_t>(u)] = 1;
                vertices.push_back(u);
            }
        }
    }
}

int Unfolder::relax(std::vector<int>& vertices) noexcept {
    const Eigen::MatrixX3d& rest = *rest_;
    Eigen::MatrixX3d& V = *V_;
    // Gauss–Seidel with over-relaxation: the displacement field inside the region converges
    // to the harmonic one fixed by its rim far faster than plain averaging.
    constexpr double omega = 1.7;
    int since_growth = 0, left = -1;
    for (int step = 1; step <= kUnfoldSteps; ++step) {
        for (int v : vertices) {
            Eigen::Vector3d d = Eigen::Vector3d::Zero();
            const int b = adj_.begin(v), e = adj_.end(v);
            if (e == b) continue;
            for (int j = b; j < e; ++j) {
                const int u = adj_.items[static_cast<size_t>(j)];
                d += (V.row(u) - rest.row(u)).transpose();
            }
            const Eigen::Vector3d cur = (V.row(v) - rest.row(v)).transpose();
            const Eigen::Vector3d target = d / (e - b);
            V.row(v) = (rest.row(v).transpose() + cur + omega * (target - cur)).transpose();
        }
        if (step % 10 == 0) {
            left = count_turned(vertices);
            if (left == 0) return 0;
            since_growth += 10;
            if (since_growth >= 30) {  // not yet: widen the region by a ring
                grow(vertices);
                since_growth = 0;
            }
        }
    }
    return left < 0 ? count_turned(vertices) : left;
}

void Unfolder::unfold(Eigen::MatrixX3d& V, const Eigen::Matrix3d& rotation) noexcept {
    if (!F_ || V.rows() != rest_->rows()) return;
    V_ = &V;
    rot_ = rotation;
    const Eigen::MatrixX3i& F = *F_;
    for (int v : region_) in_region_[static_cast<size_t>(v)] = 0;
    region_.clear();
    folded_before_ = 0;
    for (int t : check_tris_) {
        if (!turned(t)) continue;
        ++folded_before_;
        for (int k = 0; k < 3; ++k) {
            const int v = F(t, k);
            if (movable_[static_cast<size_t>(v)] && !in_region_[static_cast<size_t>(v)]) {
                in_region_[static_cast<size_t>(v)] = 1;
                region_.push_back(v);
            }
        }
    }
    finish();
    V_ = nullptr;
}

void Unfolder::finish() noexcept {
    folded_after_ = folded_before_;
    if (folded_before_ == 0 || region_.empty()) return;
    Eigen::MatrixX3d& V = *V_;
    V_before_ = V;  // same size: no allocation
    grow(region_);
    grow(region_);
    // Each connected piece of the region on its own, so that how one fold is relaxed never
    // depends on another elsewhere on the face.
    folded_after_ = 0;
    const size_t seeds = region_.size();
    for (size_t s = 0; s < seeds; ++s) {
        const int v0 = region_[s];
        if (taken_[static_cast<size_t>(v0)]) continue;
        piece_.clear();
        piece_.push_back(v0);
        taken_[static_cast<size_t>(v0)] = 1;
        for (size_t i = 0; i < piece_.size(); ++i) {
            const int v = piece_[i];
            for (int j = adj_.begin(v); j < adj_.end(v); ++j) {
                const int u = adj_.items[static_cast<size_t>(j)];
                if (in_region_[static_cast<size_t>(u)] && !taken_[static_cast<size_t>(u)]) {
                    taken_[static_cast<size_t>(u)] = 1;
                    piece_.push_back(u);
                }
            }
        }
        // How far the piece's worst triangle has turned (0: edge on, 1: right over): a fold
        // that has barely turned is relaxed barely, so the result does not jump when a
        // triangle tips past edge-on.
        double depth = 0;
        for (int v : piece_)
            for (int i = tris_.begin(v); i < tris_.end(v); ++i)
                depth = std::max(depth, turn_depth(tris_.items[static_cast<size_t>(i)]));
        const size_t before = piece_.size();
        folded_after_ += relax(piece_);
        const double w = smoothstep(0, kFullUnfoldDepth, depth);
        if (w < 1)
            for (int v : piece_) V.row(v) = V_before_.row(v) + w * (V.row(v) - V_before_.row(v));
        for (size_t i = before; i < piece_.size(); ++i) {  // rings it grew belong to the region now
            taken_[static_cast<size_t>(piece_[i])] = 1;
            region_.push_back(piece_[i]);
        }
    }
    for (int v : region_) taken_[static_cast<size_t>(v)] = 0;
}

}  // namespace mofrag::geometry
