#pragma once
// Baseline deformers for comparison with BIDs.
#include <Eigen/Core>
#include <vector>

#include "deform/deformer.h"
#include "deform/triangulation.h"

namespace mofrag::deform {

/// RBF displacement interpolation: d(x) = Σ w_i φ(|x − p_i|) + A x + b, φ(r) = r^k, fitted to
/// the marker displacements each frame; the per-vertex kernel rows are folded with the
/// inverse system once at set-up, so a frame is one #vertices × #markers product.
class RbfDeformer : public Deformer {
public:
    /// neutral mesh (mm), rest: #markers × 3 mm; only markers with finite rest are used.
    RbfDeformer(const Mesh& neutral, const Positions& rest, const DeformOptions& options);
    void deform(const Positions& markers, const std::vector<SampleState>& state,
                Eigen::MatrixX3d& V_out) noexcept override;
    Method method() const override { return Method::Rbf; }
    int vertex_count() const override { return static_cast<int>(V_rest_.rows()); }
    int marker_count() const override { return static_cast<int>(rest_.rows()); }

private:
    Positions rest_, current_;
    Eigen::MatrixX3d V_rest_;
    Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> M_;  ///< #vertices × #markers
    Eigen::Matrix<double, 3, Eigen::Dynamic> D_;  ///< 3 × #markers displacements of the frame
    int threads_ = 0;
};

/// Flat control triangles: each vertex keeps barycentric coordinates on its closest triangle
/// and an offset in the triangle's frame; same fall-off to rigid outside as BIDs.
class LinearDeformer : public Deformer {
public:
    /// layout as for BidsDeformer (rigid markers, lip separation).
    LinearDeformer(const Mesh& neutral, const ControlTriangulation& t, const Positions& rest,
                   const DeformOptions& options, const MarkerLayout* layout = nullptr);
    void deform(const Positions& markers, const std::vector<SampleState>& state,
                Eigen::MatrixX3d& V_out) noexcept override;
    Method method() const override { return Method::Linear; }
    int vertex_count() const override { return static_cast<int>(att_.size()); }
    int marker_count() const override { return static_cast<int>(rest_.rows()); }
    Eigen::MatrixX3i control_triangles() const override { return T_; }

private:
    struct Attach {
        double a, b, c, o1, o2, o3, w;
        int tri;
    };
    Eigen::MatrixX3i T_;
    Positions rest_, current_;
    Eigen::MatrixX3d V_rest_;
    std::vector<Attach> att_;
    std::vector<Eigen::Matrix<double, 3, 4>> frames_;  ///< per triangle: origin, e1, e2, e3
    Eigen::VectorXd rigid_weight_;  ///< #markers: 1 on the rigid rows
    int threads_ = 0;
};

/// Rigid motion (R, t) that best maps rest onto current (#markers × 3 each, mm) under
/// `weights` (#markers, ≥ 0; see mofrag::rigid_alignment): identity when fewer than 3 rows
/// carry weight or they are collinear. No allocation.
void rigid_fit(const Positions& rest, const Positions& current, const Eigen::VectorXd& weights,
               Eigen::Matrix3d* R, Eigen::Vector3d* t) noexcept;

/// Weights for rigid_fit: 1 on `rows`, 0 on the other of `markers` rows.
Eigen::VectorXd rigid_weights(int markers, const std::vector<int>& rows);

/// Forehead, nose and jig rows of layout if there are ≥ 3 among `used`, else `used`.
std::vector<int> rigid_rows(const MarkerLayout* layout, const std::vector<int>& used);

/// Replaces rows of `current` whose state has a position and finite values by `markers`;
/// others keep their previous value (the last valid position). No allocation.
void hold_invalid(const Positions& markers, const std::vector<SampleState>& state,
                  Positions& current) noexcept;

}  // namespace mofrag::deform
