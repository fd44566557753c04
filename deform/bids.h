#pragma once
// The BIDs deformer (§5.2): control surface + rest attachment + per-frame reconstruction.
#include <Eigen/Core>
#include <vector>

#include "deform/bezier_surface.h"
#include "deform/deformer.h"
#include "deform/projection.h"

namespace mofrag::deform {

/// def(V) = w·(B'(u, v) + F'(u, v)·offset) + (1 − w)·(R V + t): B', F' the moved surface and
/// its frame, (R, t) the rigid fit of the markers (fall-off outside the surface).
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
    std::vector<int> blend_;            ///< mesh vertices with weight < 1 (rigid fall-off)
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
