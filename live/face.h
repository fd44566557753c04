#pragma once
// The face stage of the live path: head-space markers of the source's layout → the bound
// face's skin markers (by name, through the binding's retarget warp when it has one) → the
// deformer → the mesh in mesh space. Head space is mesh space: the engine seeds the cleaning
// chain with the binding's jig rest positions, so there is no second rigid fit here.
// The binding's rigid parts are applied after the deformer: a head part keeps its rest
// positions (head space = mesh space), a jaw part follows the rigid transform that maps the
// jaw markers' rest positions onto their current ones (the Jaw and Chin groups, with the
// LipLower group when those are exactly 3; without 3 of those the Chin and LipLower groups, then the markers below the top of the jaw parts). With
// fewer than 3 such markers, or while they are degenerate, a jaw part holds its last pose
// (the rest pose at first).
// Skin round the eyes (the eyelids) is blended towards the head as it nears an eye part: a
// skin vertex within eye_seam_inner_mm of a head-following part that is not in the mouth
// stays with the head, one beyond eye_seam_outer_mm follows the skin surface, smoothstep in
// between; skin near a marker still follows it (weight at least 1 − smoothstep(0,
// eye_seam_outer_mm, distance to the nearest marker at rest), so a marker on a lid moves the
// lid). So the lids stay closed over the eyes however far the cheeks below them move.
// The mouth's inside (the mouth socket, the inner lips' back) is blended towards the rigid
// mouth: a skin vertex within mouth_inside_reach_mm of a mouth part (teeth, gums, tongue)
// that lies behind the lips (behind the control triangles with a lip marker, by its distance
// to them: smoothstep from mouth_inside_depth_start_mm to mouth_inside_depth_end_mm) moves
// with the head above the lips' meeting line and with the jaw below it (smoothstep from
// mouth_inside_blend_gaps lip gaps below the line to as many above; line and gap from the upper
// and the lower lip markers' mean heights, mesh +Y up), instead of being pulled by the skin
// surface across the open mouth. Shallower skin (the lips themselves) follows the surface,
// except the strip between the lips and that rigid inside: skin less than
// mouth_strip_depth_mm behind the lip triangles and more than mouth_strip_behind_front_mm
// along the skin (over mesh edges near the mouth parts) from the lips' front has its
// displacement relaxed towards its neighbours' (mouth_strip_sweeps Gauss-Seidel sweeps a frame,
// after the rigid parts), so it blends from the lips' motion to the head's and the jaw's and
// the lips' parting stretches all of it a little rather than a few edges at the mouth corners
// (where the deformer's lip triangles meet) a lot.
// It needs jaw parts (and so jaw markers) and head space = mesh space (the jig's rest known).
// Skin that folds over (options.unfold, off by default: see DeformOptions::unfold): after the
// deformer and the rigid parts, triangles turned over against their rest normals are relaxed
// by geometry::Unfolder (geometry/unfold.h says how); lip, head, jaw and skin-part vertices
// are held.
// Teeth stay behind the lips: after the deformer and the rigid parts (and unfolding), a tooth
// vertex that would stand in front (mesh +Z) of the skin that lay in front of the teeth at
// rest (the lips, the mouth corners, the cheeks, within teeth_cover_reach_mm across of a
// tooth), where that skin faces the front and lies over it across (mesh X, Y), is put
// teeth_behind_lips_mm behind it. The lips move
// with their markers and the teeth rigidly with the head or the jaw; where a mouth corner is
// drawn in (on the real take as the singer's mouth opens wide) the skin cut across the arch
// of the teeth, and the corner teeth stood out through it.
// Parts that follow the skin (eyelashes, deform/face_parts.h) are applied last: each of
// their vertices moves by the weighted displacement of the skin_anchor_count skin vertices
// nearest to it at rest (weights 1 / distance), so a lash stays on its lid.
// Rigid parts and the lips (vertices whose nearest skin marker at rest is a lip marker: lips
// pressed together fold as real skin does) are never moved. Where nothing folds this costs one pass over the triangles.
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <memory>
#include <string>
#include <vector>

#include "core/marker_frame.h"
#include "core/marker_layout.h"
#include "core/take.h"
#include "deform/deformer.h"
#include "deform/face_binding.h"
#include "geometry/unfold.h"

namespace mofrag::live {

/// Drives one face binding from frames of one source layout. Per-frame drive() never
/// allocates, never throws.
class Face {
public:
    /// Throws UsageError when fewer than 3 of the binding's skin markers are in `layout`
    /// (naming how many it shares), mofrag::Error when the deformer cannot be built.
    Face(std::shared_ptr<const deform::FaceBinding> binding, const MarkerLayout& layout, deform::Method method,
         const deform::DeformOptions& options);

    /// head: a frame of the source layout in head space (= mesh space). Markers without a
    /// usable position hold their last one. Writes the mesh (#vertices × 3, mm, mesh space).
    void drive(const MarkerFrame& head) noexcept;
    const Eigen::MatrixX3d& vertices() const { return V_; }

    const deform::FaceBinding& binding() const { return *binding_; }
    std::shared_ptr<const deform::FaceBinding> binding_ptr() const { return binding_; }
    const deform::Deformer& deformer() const { return *deformer_; }
    /// Skin markers found in the source layout.
    int matched_markers() const { return matched_; }
    /// Per skin marker of the binding: its row in the source layout (-1 if absent).
    const std::vector<int>& source_rows() const { return rows_; }
    /// The deformer's control triangulation in rows of the source layout (triangles with a
    /// corner the source lacks are left out).
    const Eigen::MatrixX3i& control_triangles() const { return triangles_; }
    /// Rows of the binding's skin markers (binding().face) the jaw parts follow; empty when
    /// there are no jaw parts or too few markers to fit their motion.
    const std::vector<int>& jaw_markers() const { return jaw_markers_; }
    /// The last fitted jaw motion (mesh space, rest → current); identity before the first.
    const Eigen::Isometry3d& jaw_pose() const { return jaw_pose_; }
    /// Skin vertices blended towards the head near the eyes, and their weights (0 = head,
    /// 1 = skin surface), in the same order.
    const std::vector<int>& eye_seam_vertices() const { return seam_vertices_; }
    const std::vector<double>& eye_seam_weights() const { return seam_weights_; }

    /// Triangles turned over in the last frame before / after unfolding.
    int folded_before() const { return unfolder_.folded_before(); }
    int folded_after() const { return unfolder_.folded_after(); }

    /// The mouth's inside blended towards the rigid mouth, its weights (1 = rigid) and the
    /// head's share of the rigid motion (1 = head, 0 = jaw), in the same order.
    const std::vector<int>& mouth_inside_vertices() const { return mouth_vertices_; }
    const std::vector<double>& mouth_inside_weights() const { return mouth_weights_; }
    /// The strip between the lips and the rigid inside, relaxed each frame.
    const std::vector<int>& mouth_strip_vertices() const { return strip_; }

    static constexpr double eye_seam_inner_mm = 1.5;
    static constexpr double eye_seam_outer_mm = 12;
    static constexpr double mouth_inside_reach_mm = 15;
    static constexpr double mouth_inside_depth_start_mm = 8;
    static constexpr double mouth_inside_depth_end_mm = 20;
    static constexpr double mouth_inside_blend_gaps = 2;
    static constexpr double mouth_strip_depth_mm = 10;
    static constexpr double mouth_strip_behind_front_mm = 4;
    static constexpr int mouth_strip_sweeps = 5;
    /// Skin vertices a vertex of a part that follows the skin (a lash) is carried by.
    static constexpr int skin_anchor_count = 4;
    /// Teeth behind the lips: the skin that may come over the teeth is the skin in front of the
    /// teeth at rest within this distance across (mesh X, Y) of one, mm.
    static constexpr double teeth_cover_reach_mm = 8;
    /// Cell size of the grid over mesh X, Y in which the teeth find that skin each frame, mm.
    static constexpr double teeth_cell_mm = 2;
    /// How far behind that skin a tooth is put when it would stand in front of it, mm.
    static constexpr double teeth_behind_lips_mm = 0.5;
    /// A tooth more than teeth_cover_reach_mm in front of that skin is pushed less and less,
    /// not at all from this much further on, mm (no jump as it crosses over).
    static constexpr double teeth_push_fade_mm = 4;
    /// The most a tooth's push may change from one frame to the next, mm.
    static constexpr double teeth_push_step_mm = 1.0;

private:
    std::shared_ptr<const deform::FaceBinding> binding_;
    std::unique_ptr<deform::Deformer> deformer_;
    std::vector<int> rows_;
    Eigen::MatrixX3i triangles_;
    Positions P_, warped_;
    std::vector<SampleState> state_;
    Eigen::MatrixX3d V_;
    int matched_ = 0;
    std::vector<int> head_vertices_, jaw_vertices_, jaw_markers_;
    Eigen::Matrix3Xd jaw_from_, jaw_to_;  // 3 × #jaw markers, mesh space
    std::vector<double> jaw_weights_;
    Eigen::Isometry3d jaw_pose_ = Eigen::Isometry3d::Identity();
    std::vector<int> seam_vertices_;
    std::vector<double> seam_weights_;
    std::vector<int> mouth_vertices_;
    std::vector<double> mouth_weights_, mouth_head_share_;
    void find_eye_seam();
    void find_mouth_inside();
    // The mouth strip (relaxed each frame) and its vertices' neighbours (strip_next_ from
    // strip_start_[k] to strip_start_[k + 1]).
    std::vector<int> strip_, strip_start_, strip_next_;
    void setup_mouth_strip();
    void relax_mouth_strip() noexcept;
    void apply_rigid_parts(const Positions& markers) noexcept;
    // Parts that ride the skin (eyelashes on the lids): per vertex, its anchors (the skin
    // vertices nearest to it at rest, skin_anchor_[skin_anchor_start_[k] ..
    // skin_anchor_start_[k + 1]]) and their weights (summing to 1).
    std::vector<int> skin_part_vertices_, skin_anchor_start_, skin_anchor_;
    std::vector<double> skin_anchor_weights_;
    void find_skin_anchors();
    void apply_skin_parts() noexcept;
    // Teeth kept behind the lips: the teeth's vertices, the skin triangles in front of the
    // teeth at rest (cover_tris_, their normals each frame in cover_n_, turned to the mesh's
    // outside by cover_sign_), and each frame a grid over mesh X, Y of cells teeth_cell_mm
    // wide from grid_lo_ (grid_nx_ × grid_ny_) holding the triangles that reach into each
    // (cell_items_[cell_start_[c] .. cell_start_[c + 1]], with cell_fill_ as scratch).
    std::vector<int> teeth_vertices_, cover_tris_, cell_start_, cell_fill_, cell_items_;
    std::vector<double> teeth_push_;  // per tooth vertex: how far back it is put this frame, mm
    std::vector<double> cover_sign_;
    Eigen::MatrixX3d cover_n_;
    Eigen::Vector2d grid_lo_ = Eigen::Vector2d::Zero();
    int grid_nx_ = 0, grid_ny_ = 0;
    void find_teeth_cover();
    void keep_teeth_behind_lips() noexcept;
    // Unfolding (set up once; per-frame scratch preallocated).
    bool unfold_ = false;
    geometry::Unfolder unfolder_;
    Eigen::Matrix3d rot_ = Eigen::Matrix3d::Identity();  // the mesh's rotation from rest, this frame
    Eigen::Matrix3Xd rot_from_, rot_to_;       // 3 × the vertices it is fitted on: at rest, this frame
    void setup_unfold();
    void unfold() noexcept;
    void track_mesh_rotation() noexcept;
    bool track_rotation_ = true;               // mesh space is not head space (no jig rest)
};

/// Checks a take against a face as `deform` checks its markers (deform::check_markers_on_mesh):
/// the binding's skin markers found in `take` (by name), at the first frame where at least 3
/// of them have a position, in head space: mapped onto the binding's jig rest when it is known
/// and the frame has at least 3 of its jig markers, else as captured (head space is capture
/// space then). Throws FormatError (naming the face's mesh) when they are not on the mesh.
/// Takes sharing fewer than 3 skin markers with the face pass (they show markers only).
void check_take_on_face(const deform::FaceBinding& binding, const Take& take);

}  // namespace mofrag::live
