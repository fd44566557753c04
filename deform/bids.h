#pragma once
// The BIDs deformer (§5.2): control surface + rest attachment + per-frame reconstruction.
#include <Eigen/Core>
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
    // Per-frame data, vertices sorted by patch so each patch is one SIMD loop with its net
    // broadcast: structure of arrays, sorted order.
    std::vector<double> su_, sv_, so1_, so2_, so3_;
    std::vector<double> sx_, sy_, sz_;  ///< reconstructed positions, sorted order
    std::vector<int> sidx_;             ///< mesh vertex of each sorted entry
    std::vector<int> slot_;             ///< sorted entry of each mesh vertex (inverse of sidx_)
    std::vector<int> patch_begin_;      ///< #patches + 1 offsets into the sorted arrays
    static constexpr int kShepardNeighbours = 8;
    void setup_outside(double falloff_start_mm, const std::vector<signed char>& side);
    std::vector<int> blend_;            ///< mesh vertices beyond the surface boundary (or weight < 1)
    std::vector<double> follow_;        ///< per blend_ entry: share of its own boundary frame (1 at the boundary)
    std::vector<int> shepard_idx_;      ///< per blend_ entry: kShepardNeighbours anchor slots (−1 unused)
    std::vector<double> shepard_w_;     ///< ... and their normalised weights
    std::vector<int> anchor_rows_;      ///< mesh rows of the inside vertices shepard_idx_ refers to (by slot)
    std::vector<double> blend_rest_;    ///< rest x, y, z of the blend_ rows, three planes
    std::vector<double> blend_weight_;  ///< fall-off weight of the blend_ rows
    std::vector<double> anchor_disp_;   ///< per slot, per frame: displacement from the rigid motion (x, y, z)
    BezierSurface surface_;
    Positions rest_;
    Positions current_;          ///< markers with invalid ones held
    Eigen::MatrixX3d V_rest_;
    std::vector<SurfaceAttachment> att_;
    std::vector<Eigen::Matrix<double, 22, 3>> eval_nets_;  ///< per patch: 10 points, 6 d/du, 6 d/dv
    std::vector<int> rigid_markers_;
    int threads_ = 0;
};

}  // namespace mofrag::deform
