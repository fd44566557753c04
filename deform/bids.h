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
    /// forehead / nose / jig markers drive the rigid fall-off (else every triangulated marker;
    /// none with options.head_space: the identity)
    /// and vertices never attach to the other lip (see lip_sides).
    BidsDeformer(const Mesh& neutral, const ControlTriangulation& t, const Positions& rest,
                 const DeformOptions& options, const MarkerLayout* layout = nullptr);
    ~BidsDeformer() override;
    void deform(const Positions& markers, const std::vector<SampleState>& state,
                Eigen::MatrixX3d& V_out) noexcept override;
    Method method() const override { return Method::Bids; }
    int vertex_count() const override;
    int marker_count() const override;
    std::vector<SurfacePatch> control_surface() const override;
    Eigen::MatrixX3i control_triangles() const override;

    /// The surface (current pose).
    const BezierSurface& surface() const;
    /// Rest attachment of every vertex.
    const std::vector<SurfaceAttachment>& attachments() const;

private:
    struct Impl;  // set-up stages, per-thread blocks and kernels: deform/bids.cpp
    std::unique_ptr<Impl> impl_;
};

}  // namespace mofrag::deform
