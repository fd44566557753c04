#include "live/face.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

#include "core/error.h"
#include "core/rigid_alignment.h"
#include "deform/projection.h"
#include "geometry/adjacency.h"
#include "geometry/closest_point.h"
#include "geometry/geodesic.h"
#include "geometry/part_names.h"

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
    deformer_ = deform::make_deformer(method, b, options);  // in head space with the jig's rest known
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

    const int nv = b.mesh->vertex_count();
    double jaw_top = -std::numeric_limits<double>::infinity();
    for (const deform::RigidPart& part : b.rigid_parts) {
        auto& out = part.follows == deform::RigidPart::Follows::jaw    ? jaw_vertices_
                    : part.follows == deform::RigidPart::Follows::skin ? skin_part_vertices_
                                                                       : head_vertices_;
        for (int v : part.vertices)
            if (v >= 0 && v < nv) {
                out.push_back(v);
                if (part.follows == deform::RigidPart::Follows::jaw) jaw_top = std::max(jaw_top, b.mesh->V(v, 1));
            }
    }
    if (!jaw_vertices_.empty()) {
        auto pick = [&](auto&& keep) {
            std::vector<int> rows;
            for (int k = 0; k < b.face.size(); ++k)
                if (rows_[static_cast<size_t>(k)] >= 0 && keep(k)) rows.push_back(k);
            return rows;
        };
        // The chin rides the mandible as well as the jaw line does (on the ICT FaceKit both
        // together follow its jawOpen teeth best).
        jaw_markers_ = pick([&](int k) { return b.face[k].group == MarkerGroup::Jaw || b.face[k].group == MarkerGroup::Chin; });
        // A few chin markers alone lie nearly in a line across the chin and leave the jaw's
        // opening (a turn about that line) barely fixed: the lower lip rides with them then (on
        // the real take's 3 chin markers and the ICT jawOpen, the lower teeth's error falls
        // from 6.4 to 4.2 mm).
        if (jaw_markers_.size() == 3)
            jaw_markers_ = pick([&](int k) {
                return b.face[k].group == MarkerGroup::Chin || b.face[k].group == MarkerGroup::Jaw ||
                       b.face[k].group == MarkerGroup::LipLower;
            });
        if (jaw_markers_.size() < 3)
            jaw_markers_ = pick([&](int k) {
                return b.face[k].group == MarkerGroup::Chin || b.face[k].group == MarkerGroup::LipLower;
            });
        if (jaw_markers_.size() < 3) jaw_markers_ = pick([&](int k) { return b.rest(k, 1) <= jaw_top; });
        if (jaw_markers_.size() < 3) {
            jaw_markers_.clear();
            head_vertices_.insert(head_vertices_.end(), jaw_vertices_.begin(), jaw_vertices_.end());
            jaw_vertices_.clear();
        }
    }
    const auto nj = static_cast<Eigen::Index>(jaw_markers_.size());
    jaw_from_.resize(3, nj);
    jaw_to_.resize(3, nj);
    jaw_weights_.assign(jaw_markers_.size(), 1.0);
    for (Eigen::Index j = 0; j < nj; ++j) jaw_from_.col(j) = b.rest.row(jaw_markers_[static_cast<size_t>(j)]).transpose();
    find_eye_seam();
    find_skin_anchors();
    find_teeth_cover();
    if (!jaw_markers_.empty() && b.has_jig_rest()) {
        find_mouth_inside();
        if (!options.mouth_inside) {
            mouth_vertices_.clear();
            mouth_weights_.clear();
            mouth_head_share_.clear();
        }
        if (!options.mouth_strip) strip_.clear();
        setup_mouth_strip();
    }
    unfold_ = options.unfold;
    if (unfold_) setup_unfold();
}

void Face::setup_unfold() {
    const Mesh& m = *binding_->mesh;
    const int nv = m.vertex_count();
    std::vector<char> movable(static_cast<size_t>(nv), 1);
    // The lips (and what lies behind them, the mouth's inside) are left alone: lips pressed
    // together turn triangles over as real skin does, and unfolding them would part the lips.
    const deform::FaceBinding& b = *binding_;
    for (int v = 0; v < nv; ++v) {
        double best = std::numeric_limits<double>::infinity();
        MarkerGroup group = MarkerGroup::Other;
        for (int k = 0; k < b.face.size(); ++k) {
            const double d = (m.V.row(v) - b.rest.row(k)).squaredNorm();
            if (d < best) best = d, group = b.face[k].group;
        }
        if (group == MarkerGroup::LipUpper || group == MarkerGroup::LipLower) movable[static_cast<size_t>(v)] = 0;
    }
    for (int v : head_vertices_) movable[static_cast<size_t>(v)] = 0;
    for (int v : jaw_vertices_) movable[static_cast<size_t>(v)] = 0;
    for (int v : skin_part_vertices_) movable[static_cast<size_t>(v)] = 0;
    unfolder_ = geometry::Unfolder(m.V, m.F, std::move(movable));
    // With the jig's rest known, mesh space is head space: the mesh does not turn with the head.
    track_rotation_ = !binding_->has_jig_rest();
    // The mesh's rotation is fitted on about 2,000 of its vertices: the rotation of the whole,
    // not of any detail.
    const Eigen::Index stride = std::max<Eigen::Index>(1, m.V.rows() / 2000);
    const Eigen::Index used = (m.V.rows() + stride - 1) / stride;
    rot_from_.resize(3, used);
    rot_to_.resize(3, used);
    for (Eigen::Index k = 0; k < used; ++k) rot_from_.col(k) = m.V.row(k * stride).transpose();
}

void Face::unfold() noexcept {
    // The mesh's rotation from rest (a face whose mesh space is not head space turns with the
    // head): triangles are judged against their rest normals turned with it.
    if (track_rotation_) track_mesh_rotation();
    unfolder_.unfold(V_, rot_);
}

void Face::track_mesh_rotation() noexcept {
    const Eigen::Index stride = std::max<Eigen::Index>(1, V_.rows() / 2000);
    for (Eigen::Index k = 0; k < rot_to_.cols(); ++k) rot_to_.col(k) = V_.row(k * stride).transpose();
    const auto T = rigid_alignment(rot_from_, rot_to_, nullptr);
    if (T)
        rot_ = T->linear();
    else
        rot_.setIdentity();
}

namespace {

// Teeth, gums, tongue or a part named for the mouth.
bool mouth_part(const std::string& name) {
    const geometry::PartClass c = geometry::classify_part(name);
    return c.oral() || c.mouth;
}

}  // namespace

void Face::find_eye_seam() {
    const deform::FaceBinding& b = *binding_;
    const Eigen::MatrixX3d& V = b.mesh->V;
    const int nv = b.mesh->vertex_count();
    std::vector<char> rigid(static_cast<size_t>(nv), 0);
    std::vector<int> eye;
    for (const deform::RigidPart& part : b.rigid_parts) {
        // The lashes, which ride the lids, still mark where the eye is.
        const bool is_eye = part.follows != deform::RigidPart::Follows::jaw && !mouth_part(part.name);
        for (int v : part.vertices)
            if (v >= 0 && v < nv) {
                rigid[static_cast<size_t>(v)] = 1;
                if (is_eye) eye.push_back(v);
            }
    }
    if (eye.empty()) return;
    Eigen::Vector3d lo = V.row(eye[0]).transpose(), hi = lo;
    for (int v : eye) {
        lo = lo.cwiseMin(V.row(v).transpose());
        hi = hi.cwiseMax(V.row(v).transpose());
    }
    lo.array() -= eye_seam_outer_mm;
    hi.array() += eye_seam_outer_mm;
    const double r2 = eye_seam_outer_mm * eye_seam_outer_mm;
    for (int v = 0; v < nv; ++v) {
        if (rigid[static_cast<size_t>(v)]) continue;
        const Eigen::Vector3d x = V.row(v).transpose();
        if ((x.array() < lo.array()).any() || (x.array() > hi.array()).any()) continue;
        double best = r2;
        for (int e : eye) best = std::min(best, (V.row(e).transpose() - x).squaredNorm());
        if (best >= r2) continue;
        // Skin near a marker follows it: a marker on the lid moves the lid.
        double near_marker = r2;
        for (Eigen::Index k = 0; k < b.rest.rows(); ++k) near_marker = std::min(near_marker, (b.rest.row(k).transpose() - x).squaredNorm());
        const double w = std::max(deform::smoothstep(eye_seam_inner_mm, eye_seam_outer_mm, std::sqrt(best)),
                                  1 - deform::smoothstep(0, eye_seam_outer_mm, std::sqrt(near_marker)));
        if (w >= 1) continue;
        seam_vertices_.push_back(v);
        seam_weights_.push_back(w);
    }
}

namespace {

bool lip(MarkerGroup g) { return g == MarkerGroup::LipUpper || g == MarkerGroup::LipLower; }

}  // namespace

void Face::find_mouth_inside() {
    const deform::FaceBinding& b = *binding_;
    const Eigen::MatrixX3d& V = b.mesh->V;
    const int nv = b.mesh->vertex_count();
    std::vector<char> rigid(static_cast<size_t>(nv), 0);
    std::vector<int> mouth;
    for (const deform::RigidPart& part : b.rigid_parts) {
        const bool in_mouth = part.follows == deform::RigidPart::Follows::jaw || mouth_part(part.name);
        for (int v : part.vertices)
            if (v >= 0 && v < nv) {
                rigid[static_cast<size_t>(v)] = 1;
                if (in_mouth) mouth.push_back(v);
            }
    }
    // The lips' meeting line and gap (mean heights of the upper and lower lip markers).
    double up = 0, low = 0;
    int nu = 0, nl = 0;
    for (int k = 0; k < b.face.size(); ++k) {
        if (rows_[static_cast<size_t>(k)] < 0) continue;
        if (b.face[k].group == MarkerGroup::LipUpper) up += b.rest(k, 1), ++nu;
        if (b.face[k].group == MarkerGroup::LipLower) low += b.rest(k, 1), ++nl;
    }
    if (mouth.empty() || nu == 0 || nl == 0) return;
    up /= nu;
    low /= nl;
    const double line = 0.5 * (up + low), reach = mouth_inside_blend_gaps * std::max(1.0, up - low);
    // The control triangles with a lip marker, each with its normal facing forward (+Z).
    std::vector<Eigen::Matrix3d> lips;  // columns a, b, c
    std::vector<Eigen::Vector3d> fronts;
    const Eigen::MatrixX3i T = deformer_->control_triangles();
    for (Eigen::Index t = 0; t < T.rows(); ++t) {
        if (!lip(b.face[T(t, 0)].group) && !lip(b.face[T(t, 1)].group) && !lip(b.face[T(t, 2)].group)) continue;
        Eigen::Matrix3d abc;
        for (int c = 0; c < 3; ++c) abc.col(c) = b.rest.row(T(t, c)).transpose();
        Eigen::Vector3d n = (abc.col(1) - abc.col(0)).cross(abc.col(2) - abc.col(0));
        if (!(n.norm() > 0)) continue;
        n.normalize();
        if (n.z() < 0) n = -n;
        lips.push_back(abc);
        fronts.push_back(n);
    }
    if (lips.empty()) return;
    Eigen::Vector3d lo = V.row(mouth[0]).transpose(), hi = lo;
    for (int v : mouth) {
        lo = lo.cwiseMin(V.row(v).transpose());
        hi = hi.cwiseMax(V.row(v).transpose());
    }
    lo.array() -= mouth_inside_reach_mm;
    hi.array() += mouth_inside_reach_mm;
    const double r2 = mouth_inside_reach_mm * mouth_inside_reach_mm;
    // The skin near the mouth parts and its depth behind the lips (the distance to the nearest
    // lip triangle, on its back side; 0 in front).
    std::vector<int> near;
    std::vector<double> depth(static_cast<size_t>(nv), -1);  // -1: not near the mouth
    for (int v = 0; v < nv; ++v) {
        if (rigid[static_cast<size_t>(v)]) continue;
        const Eigen::Vector3d x = V.row(v).transpose();
        if ((x.array() < lo.array()).any() || (x.array() > hi.array()).any()) continue;
        double near_mouth = r2;
        for (int m : mouth) near_mouth = std::min(near_mouth, (V.row(m).transpose() - x).squaredNorm());
        if (near_mouth >= r2) continue;
        double best = std::numeric_limits<double>::infinity(), d_behind = 0;
        for (size_t t = 0; t < lips.size(); ++t) {
            const Eigen::Vector3d p = geometry::closest_on_triangle(x, lips[t].col(0), lips[t].col(1), lips[t].col(2));
            const double d = (x - p).norm();
            if (d < best) best = d, d_behind = (p - x).dot(fronts[t]) > 0 ? d : 0.0;
        }
        depth[static_cast<size_t>(v)] = d_behind;
        near.push_back(v);
    }
    // The way along the skin from the lips' front (depth 0) to each vertex near the mouth, over
    // mesh edges between such vertices.
    std::vector<char> near_mouth(static_cast<size_t>(nv), 0);
    std::vector<int> front;
    for (int v : near) {
        near_mouth[static_cast<size_t>(v)] = 1;
        if (depth[static_cast<size_t>(v)] == 0) front.push_back(v);
    }
    const std::vector<double> way = geometry::geodesic_distances(V, b.mesh->F, front, near_mouth);
    for (int v : near) {
        const Eigen::Vector3d x = V.row(v).transpose();
        const double dv = depth[static_cast<size_t>(v)], gv = way[static_cast<size_t>(v)];
        // The strip just behind the lips, short of the rigid inside, but not the lips' front.
        if (dv > 0 && dv < mouth_strip_depth_mm && gv > mouth_strip_behind_front_mm) strip_.push_back(v);
        const double w = deform::smoothstep(mouth_inside_depth_start_mm, mouth_inside_depth_end_mm, dv);
        if (w <= 0) continue;
        mouth_vertices_.push_back(v);
        mouth_weights_.push_back(w);
        mouth_head_share_.push_back(deform::smoothstep(line - reach, line + reach, x.y()));
    }
}

void Face::setup_mouth_strip() {
    const geometry::VertexLists adj = geometry::vertex_adjacency(binding_->mesh->vertex_count(), binding_->mesh->F);
    strip_start_.assign(1, 0);
    for (int v : strip_) {
        strip_next_.insert(strip_next_.end(), adj.items.begin() + adj.begin(v), adj.items.begin() + adj.end(v));
        strip_start_.push_back(static_cast<int>(strip_next_.size()));
    }
}

// A few Gauss-Seidel sweeps of the strip's displacement towards its neighbours' mean: a
// harmonic blend between the lips (the deformer's answer) and the rigid inside, so the lips'
// parting stretches the whole strip a little instead of a few edges where the control
// triangles meet (at the mouth corners) a lot.
void Face::relax_mouth_strip() noexcept {
    const Eigen::MatrixX3d& rest = binding_->mesh->V;
    for (int it = 0; it < mouth_strip_sweeps; ++it)
        for (size_t k = 0; k < strip_.size(); ++k) {
            Eigen::RowVector3d sum = Eigen::RowVector3d::Zero();
            for (int e = strip_start_[k]; e < strip_start_[k + 1]; ++e) {
                const int u = strip_next_[static_cast<size_t>(e)];
                sum += V_.row(u) - rest.row(u);
            }
            const int n = strip_start_[k + 1] - strip_start_[k];
            if (n > 0) V_.row(strip_[k]) = rest.row(strip_[k]) + sum / n;
        }
}

// Each vertex of a part that rides the skin (a lash) is anchored to the skin vertices nearest
// to it at rest (skin_anchor_count of them, inverse-distance weights), so the lash stays on
// the lid it grows from however the lid moves; a lash held with the head stood out past the
// eye's outer corner as the cheek raised the lid there.
void Face::find_skin_anchors() {
    skin_anchor_start_.assign(1, 0);
    skin_anchor_.clear();
    skin_anchor_weights_.clear();
    if (skin_part_vertices_.empty()) return;
    const Mesh& m = *binding_->mesh;
    const int nv = m.vertex_count();
    std::vector<char> skin(static_cast<size_t>(nv), 0);
    for (Eigen::Index t = 0; t < m.F.rows(); ++t)
        for (int c = 0; c < 3; ++c) skin[static_cast<size_t>(m.F(t, c))] = 1;
    for (const deform::RigidPart& part : binding_->rigid_parts)
        for (int v : part.vertices)
            if (v >= 0 && v < nv) skin[static_cast<size_t>(v)] = 0;
    std::vector<std::pair<double, int>> near;
    for (int v : skin_part_vertices_) {
        near.clear();
        for (int u = 0; u < nv; ++u) {
            if (!skin[static_cast<size_t>(u)]) continue;
            const double d = (m.V.row(u) - m.V.row(v)).squaredNorm();
            if (near.size() < static_cast<size_t>(skin_anchor_count) || d < near.back().first) {
                if (near.size() == static_cast<size_t>(skin_anchor_count)) near.pop_back();
                near.insert(std::upper_bound(near.begin(), near.end(), std::pair{d, u}), std::pair{d, u});
            }
        }
        double sum = 0;
        for (const auto& [d, u] : near) sum += 1 / (std::sqrt(d) + 1e-3);
        for (const auto& [d, u] : near) {
            skin_anchor_.push_back(u);
            skin_anchor_weights_.push_back(1 / (std::sqrt(d) + 1e-3) / sum);
        }
        skin_anchor_start_.push_back(static_cast<int>(skin_anchor_.size()));
    }
}

void Face::apply_skin_parts() noexcept {
    const Eigen::MatrixX3d& rest = binding_->mesh->V;
    for (size_t k = 0; k < skin_part_vertices_.size(); ++k) {
        Eigen::RowVector3d move = Eigen::RowVector3d::Zero();
        for (int e = skin_anchor_start_[k]; e < skin_anchor_start_[k + 1]; ++e) {
            const int u = skin_anchor_[static_cast<size_t>(e)];
            move += skin_anchor_weights_[static_cast<size_t>(e)] * (V_.row(u) - rest.row(u));
        }
        const int v = skin_part_vertices_[k];
        V_.row(v) = rest.row(v) + move;
    }
}

namespace {

// Barycentric coordinates of (x, y) in the projection of triangle abc onto mesh X, Y; false
// when outside (or the projection is degenerate).
bool covers(const Eigen::RowVector3d& a, const Eigen::RowVector3d& b, const Eigen::RowVector3d& c, double x, double y,
            double& z) {
    const double d = (b.x() - a.x()) * (c.y() - a.y()) - (b.y() - a.y()) * (c.x() - a.x());
    if (std::abs(d) < 1e-12) return false;
    const double l1 = ((b.x() - x) * (c.y() - y) - (b.y() - y) * (c.x() - x)) / d;
    const double l2 = ((c.x() - x) * (a.y() - y) - (c.y() - y) * (a.x() - x)) / d;
    const double l3 = 1 - l1 - l2;
    if (l1 < 0 || l2 < 0 || l3 < 0) return false;
    z = l1 * a.z() + l2 * b.z() + l3 * c.z();
    return true;
}

}  // namespace

// Set-up of keep_teeth_behind_lips: the skin triangles (no corner on a part) in front of the
// teeth at rest: within teeth_cover_reach_mm across of a tooth vertex, in front of the nearest
// one across and of every one within teeth_cell_mm across of their middle (so not the mouth's
// floor or back behind the teeth). The lips and the folds at the mouth corners are there, outside and inside: as
// the upper lip rises off the upper teeth the mouth corner below them may come up behind
// them, its inside turned to the front. Each frame only the triangles that face the front
// count (an inside still facing the teeth lies between them and the lip).
void Face::find_teeth_cover() {
    teeth_vertices_.clear();
    cover_tris_.clear();
    cover_sign_.clear();
    const Mesh& m = *binding_->mesh;
    const int nv = m.vertex_count();
    std::vector<char> rigid(static_cast<size_t>(nv), 0);
    for (const deform::RigidPart& part : binding_->rigid_parts)
        for (int v : part.vertices)
            if (v >= 0 && v < nv) rigid[static_cast<size_t>(v)] = 1;
    for (const deform::RigidPart& part : binding_->rigid_parts)
        if (geometry::classify_part(part.name).teeth)
            for (int v : part.vertices)
                if (v >= 0 && v < nv) teeth_vertices_.push_back(v);
    if (teeth_vertices_.empty()) return;
    teeth_push_.assign(teeth_vertices_.size(), 0.0);
    // The winding's outside: the normals point away from the mesh's middle overall (as the
    // renderer tells a mesh's outside).
    const Eigen::RowVector3d middle = m.V.colwise().mean();
    double outward = 0;
    for (Eigen::Index t = 0; t < m.F.rows(); ++t) {
        const Eigen::RowVector3d a = m.V.row(m.F(t, 0)), b = m.V.row(m.F(t, 1)), c = m.V.row(m.F(t, 2));
        outward += (b - a).cross(c - a).dot((a + b + c) / 3.0 - middle);
    }
    const double sign = outward < 0 ? -1.0 : 1.0;
    Eigen::Vector2d lo = Eigen::Vector2d::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
    for (int v : teeth_vertices_) lo = lo.cwiseMin(m.V.row(v).head<2>().transpose()), hi = hi.cwiseMax(m.V.row(v).head<2>().transpose());
    const double r2 = teeth_cover_reach_mm * teeth_cover_reach_mm;
    for (Eigen::Index t = 0; t < m.F.rows(); ++t) {
        bool skin = true;
        for (int c = 0; c < 3; ++c) skin = skin && !rigid[static_cast<size_t>(m.F(t, c))];
        if (!skin) continue;
        const Eigen::RowVector3d mid = (m.V.row(m.F(t, 0)) + m.V.row(m.F(t, 1)) + m.V.row(m.F(t, 2))) / 3.0;
        if (mid.x() < lo.x() - teeth_cover_reach_mm || mid.x() > hi.x() + teeth_cover_reach_mm ||
            mid.y() < lo.y() - teeth_cover_reach_mm || mid.y() > hi.y() + teeth_cover_reach_mm)
            continue;
        double nearest = r2;
        int nearest_tooth = -1;
        bool in_front = true;
        for (int v : teeth_vertices_) {
            const double across = (m.V.row(v).head<2>() - mid.head<2>()).squaredNorm();
            if (across > r2) continue;
            if (across < nearest) nearest = across, nearest_tooth = v;
            if (across <= teeth_cell_mm * teeth_cell_mm && m.V(v, 2) >= mid.z()) {
                in_front = false;
                break;
            }
        }
        if (nearest_tooth < 0 || !in_front || m.V(nearest_tooth, 2) >= mid.z()) continue;
        cover_tris_.push_back(static_cast<int>(t));
        cover_sign_.push_back(sign);
    }
    cover_n_.setZero(static_cast<Eigen::Index>(cover_tris_.size()), 3);
    // The grid spans the teeth and the skin's reach round them (and as far again for the skin
    // moving): a triangle outside it is not over a tooth that stays inside it.
    const double margin = 3 * teeth_cover_reach_mm;
    grid_lo_ = lo.array() - margin;
    grid_nx_ = static_cast<int>(std::ceil((hi.x() - lo.x() + 2 * margin) / teeth_cell_mm)) + 1;
    grid_ny_ = static_cast<int>(std::ceil((hi.y() - lo.y() + 2 * margin) / teeth_cell_mm)) + 1;
    cell_start_.assign(static_cast<size_t>(grid_nx_) * static_cast<size_t>(grid_ny_) + 1, 0);
    cell_fill_.assign(cell_start_.size(), 0);
    // A triangle in at most 4 × 4 cells (its box is clipped to that): enough
    // for skin triangles a few cells across.
    cell_items_.assign(cover_tris_.size() * 16, 0);
}

void Face::keep_teeth_behind_lips() noexcept {
    if (cover_tris_.empty()) return;
    const Mesh& m = *binding_->mesh;
    const auto cell_range = [&](const Eigen::RowVector3d& a, const Eigen::RowVector3d& b, const Eigen::RowVector3d& c,
                                int& x0, int& x1, int& y0, int& y1) {
        const auto cell = [&](double v, double origin, int n) {
            return std::clamp(static_cast<int>(std::floor((v - origin) / teeth_cell_mm)), 0, n - 1);
        };
        x0 = cell(std::min({a.x(), b.x(), c.x()}), grid_lo_.x(), grid_nx_);
        x1 = std::min(cell(std::max({a.x(), b.x(), c.x()}), grid_lo_.x(), grid_nx_), x0 + 3);
        y0 = cell(std::min({a.y(), b.y(), c.y()}), grid_lo_.y(), grid_ny_);
        y1 = std::min(cell(std::max({a.y(), b.y(), c.y()}), grid_lo_.y(), grid_ny_), y0 + 3);
    };
    // The front-facing cover triangles into the grid (counting sort).
    std::fill(cell_start_.begin(), cell_start_.end(), 0);
    int x0 = 0, x1 = 0, y0 = 0, y1 = 0;
    for (size_t r = 0; r < cover_tris_.size(); ++r) {
        const int t = cover_tris_[r];
        const Eigen::RowVector3d a = V_.row(m.F(t, 0)), b = V_.row(m.F(t, 1)), c = V_.row(m.F(t, 2));
        cover_n_.row(static_cast<Eigen::Index>(r)) = cover_sign_[r] * (b - a).cross(c - a);
        if (!(cover_n_(static_cast<Eigen::Index>(r), 2) > 0)) continue;
        cell_range(a, b, c, x0, x1, y0, y1);
        for (int y = y0; y <= y1; ++y)
            for (int x = x0; x <= x1; ++x) ++cell_start_[static_cast<size_t>(y * grid_nx_ + x) + 1];
    }
    for (size_t i = 1; i < cell_start_.size(); ++i) cell_start_[i] += cell_start_[i - 1];
    std::copy(cell_start_.begin(), cell_start_.end(), cell_fill_.begin());
    for (size_t r = 0; r < cover_tris_.size(); ++r) {
        if (!(cover_n_(static_cast<Eigen::Index>(r), 2) > 0)) continue;
        const int t = cover_tris_[r];
        cell_range(V_.row(m.F(t, 0)), V_.row(m.F(t, 1)), V_.row(m.F(t, 2)), x0, x1, y0, y1);
        for (int y = y0; y <= y1; ++y)
            for (int x = x0; x <= x1; ++x) cell_items_[static_cast<size_t>(cell_fill_[static_cast<size_t>(y * grid_nx_ + x)]++)] = t;
    }
    for (size_t i = 0; i < teeth_vertices_.size(); ++i) {
        const int v = teeth_vertices_[i];
        double& pushed = teeth_push_[i];
        const double x = V_(v, 0), y = V_(v, 1);
        const int cx = static_cast<int>(std::floor((x - grid_lo_.x()) / teeth_cell_mm));
        const int cy = static_cast<int>(std::floor((y - grid_lo_.y()) / teeth_cell_mm));
        double want = 0;  // how far back this tooth should go this frame, mm
        if (cx >= 0 && cy >= 0 && cx < grid_nx_ && cy < grid_ny_) {
            const size_t cell = static_cast<size_t>(cy * grid_nx_ + cx);
            double front = -std::numeric_limits<double>::infinity(), z = 0;
            for (int e = cell_start_[cell]; e < cell_start_[cell + 1]; ++e) {
                const int t = cell_items_[static_cast<size_t>(e)];
                if (covers(V_.row(m.F(t, 0)), V_.row(m.F(t, 1)), V_.row(m.F(t, 2)), x, y, z)) front = std::max(front, z);
            }
            // A tooth far in front of the skin over it is not one the lip was drawn in behind (that
            // skin came from elsewhere, the mouth's inside turned to the front): left alone. Between
            // the two the push fades out, so that a tooth crossing over never jumps from one frame
            // to the next.
            if (std::isfinite(front)) {
                const double over = V_(v, 2) - (front - teeth_behind_lips_mm);
                const double fade = std::clamp((teeth_cover_reach_mm + teeth_push_fade_mm - over) / teeth_push_fade_mm, 0.0, 1.0);
                if (over > 0) want = fade * over;
            }
        }
        // The push changes by at most teeth_push_step_mm a frame: the skin over a tooth can
        // come and go between frames (a triangle turning to the front), the tooth may not jump.
        pushed = std::clamp(want, pushed - teeth_push_step_mm, pushed + teeth_push_step_mm);
        V_(v, 2) -= pushed;
    }
}

void Face::apply_rigid_parts(const Positions& markers) noexcept {
    const Eigen::MatrixX3d& rest = binding_->mesh->V;
    for (int v : head_vertices_) V_.row(v) = rest.row(v);
    for (size_t k = 0; k < seam_vertices_.size(); ++k) {
        const int v = seam_vertices_[k];
        V_.row(v) = rest.row(v) + seam_weights_[k] * (V_.row(v) - rest.row(v));
    }
    if (jaw_vertices_.empty()) return;
    for (size_t j = 0; j < jaw_markers_.size(); ++j) {
        const int k = jaw_markers_[j];
        const auto e = static_cast<Eigen::Index>(j);
        jaw_to_.col(e) = markers.row(k).transpose();
        // An occluded marker holds a stale position: it says nothing about the jaw now.
        jaw_weights_[j] = has_position(state_[static_cast<size_t>(k)]) ? 1.0 : 0.0;
    }
    if (auto T = rigid_alignment(jaw_from_, jaw_to_, jaw_weights_.data())) jaw_pose_ = *T;
    for (int v : jaw_vertices_) {
        const Eigen::Vector3d x = rest.row(v).transpose();
        V_.row(v) = (jaw_pose_ * x).transpose();
    }
    for (size_t k = 0; k < mouth_vertices_.size(); ++k) {
        const int v = mouth_vertices_[k];
        const Eigen::Vector3d x = rest.row(v).transpose();
        const double h = mouth_head_share_[k];
        const Eigen::Vector3d target = h * x + (1 - h) * (jaw_pose_ * x);
        V_.row(v) += mouth_weights_[k] * (target.transpose() - V_.row(v));
    }
    if (!strip_.empty()) relax_mouth_strip();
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
        apply_rigid_parts(warped_);
    } else {
        deformer_->deform(P_, state_, V_);
        apply_rigid_parts(P_);
    }
    if (unfold_) unfold();
    keep_teeth_behind_lips();
    apply_skin_parts();
}

}  // namespace mofrag::live

namespace mofrag::live {

void check_take_on_face(const deform::FaceBinding& b, const Take& take) {
    if (!b.mesh) return;
    std::vector<int> skin, jig;
    for (int k = 0; k < b.face.size(); ++k) skin.push_back(take.layout.index_of(b.face[k].name).value_or(-1));
    for (int k = 0; k < b.jig.size(); ++k) jig.push_back(take.layout.index_of(b.jig[k].name).value_or(-1));
    auto usable = [](const MarkerFrame& f, int r) { return r >= 0 && r < f.size() && f.valid(r) && f.P.row(r).allFinite(); };
    for (const MarkerFrame& f : take.frames) {
        std::vector<int> rows;
        for (int r : skin)
            if (usable(f, r)) rows.push_back(r);
        if (rows.size() < 3) continue;
        Eigen::Isometry3d to_head = Eigen::Isometry3d::Identity();
        if (b.has_jig_rest()) {
            Positions from(0, 3), to(0, 3);
            for (size_t k = 0; k < jig.size(); ++k)
                if (usable(f, jig[k])) {
                    from.conservativeResize(from.rows() + 1, 3);
                    to.conservativeResize(to.rows() + 1, 3);
                    from.row(from.rows() - 1) = f.P.row(jig[k]);
                    to.row(to.rows() - 1) = b.jig_rest.row(static_cast<Eigen::Index>(k));
                }
            if (auto T = rigid_alignment(from, to)) to_head = *T;
        }
        Positions P(static_cast<Eigen::Index>(rows.size()), 3);
        for (size_t k = 0; k < rows.size(); ++k)
            P.row(static_cast<Eigen::Index>(k)) = (to_head * Eigen::Vector3d(f.P.row(rows[k]).transpose())).transpose();
        if (b.warp) {
            Positions warped;
            b.warp->apply(P, warped);
            P = warped;
        }
        deform::check_markers_on_mesh(*b.mesh, P, b.name);
        return;
    }
}

}  // namespace mofrag::live
