#pragma once
// The face stage of the live path: head-space markers of the source's layout → the bound
// face's skin markers (by name, through the binding's retarget warp when it has one) → the
// deformer → the mesh in mesh space. Head space is mesh space: the engine seeds the cleaning
// chain with the binding's jig rest positions, so there is no second rigid fit here.
#include <Eigen/Core>
#include <memory>
#include <string>
#include <vector>

#include "core/marker_frame.h"
#include "core/marker_layout.h"
#include "deform/deformer.h"
#include "deform/face_binding.h"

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

private:
    std::shared_ptr<const deform::FaceBinding> binding_;
    std::unique_ptr<deform::Deformer> deformer_;
    std::vector<int> rows_;
    Eigen::MatrixX3i triangles_;
    Positions P_, warped_;
    std::vector<SampleState> state_;
    Eigen::MatrixX3d V_;
    int matched_ = 0;
};

}  // namespace mofrag::live
