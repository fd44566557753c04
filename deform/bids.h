#pragma once
// The BIDs deformer (§5.2): control surface + rest attachment + per-frame reconstruction.
#include <Eigen/Core>
#include <memory>
#include <vector>

#include "deform/bezier_surface.h"
#include "deform/deformer.h"
#include "deform/projection.h"

namespace mofrag::deform {

/// def(V) = B'(u, v) + F'(u, v)·offset inside the surface: B', F' the moved surface and its
/// frame. Beyond the boundary, def(V) = R V + t + w·(f·D_own + (1 − f)·D_field): (R, t) the
/// rigid fit of the markers, D_own the displacement the nearest boundary frame gives, D_field
/// a smooth (modified-Shepard) average of the nearest inside vertices' displacements, f
/// going 1 → 0 over falloff_start and w 1 → 0 from falloff_start to falloff_end.
class BidsDeformer : public Deformer {
public:
    /// See make_deformer; `t` is the control triangulation to use. With a layout, its
    /// forehead / nose / jig markers drive the rigid fall-off (else every triangulated marker)
    /// and vertices never attach to the other lip (see lip_sides).
    BidsDeformer(const Mesh& neutral, const ControlTriangulation& t, const Positions& rest,
                 const DeformOptions& options, const MarkerLayout* layout = nullptr);
    void deform(const Positions& markers, const std::vector<SampleState>& state,
                Eigen::MatrixX3d& V_out) noexcept override;
    Method method() const override { return Method::Bids; }
    int vertex_count() const override { return static_cast<int>(att_.size()); }
    int marker_count() const override { return static_cast<int>(rest_.rows()); }
    std::vector<SurfacePatch> control_surface() const override;
    Eigen::MatrixX3i control_triangles() const override { return surface_.triangulation().triangles; }

    /// The surface (current pose).
    const BezierSurface& surface() const { return surface_; }
    /// Rest attachment of every vertex.
    const std::vector<SurfaceAttachment>& attachments() const { return att_; }

private:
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
        int b0 = 0, b1 = 0;                     ///< its fall-off rows [b0, b1) (indices into blend_)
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
        std::unique_ptr<BezierSurface> surface; ///< the moved surface (none for the first block: surface_)
    };
    std::vector<Block> blocks_;
    std::vector<double> block_times(int frames);  ///< per block, ns (set-up only; see .cpp)
    static void fill_eval_nets(const BezierSurface& surface, Block& B) noexcept;
    static constexpr int kShepardNeighbours = 8;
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
    void run_block(Block& B, const double* Rt, double* out, Eigen::Index lo) noexcept;
    struct Outside;  // set-up scratch (setup_outside → constructor)
    Outside setup_outside(double falloff_start_mm, const std::vector<signed char>& side) const;
    BezierSurface surface_;
    Positions rest_;
    Positions current_;          ///< markers with invalid ones held
    Eigen::MatrixX3d V_rest_;
    std::vector<SurfaceAttachment> att_;
    Eigen::VectorXd rigid_weight_;  ///< #markers: 1 on the rigid rows
    int threads_ = 0;
};

}  // namespace mofrag::deform
