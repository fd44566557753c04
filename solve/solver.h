#pragma once
// Markers → ARKit blendshape weights and head pose, per frame.
//
// The markers' places on the rig come through a face binding (deform/face_binding.h, as
// `mofrag bind` writes it): each skin marker sits on a mesh vertex, and the binding's warp
// takes the actor's head space onto the mesh. Each rig shape's displacement at those
// vertices is one column of the basis B (3·#markers × #shapes, mm). Per frame the solver
// finds the weights w in [0, 1] minimising
//   |B w − d|² + temporal·|w − w_prev|² + ridge·|w|² + symmetry·Σ (w_L − w_R)²
//   + opposition·Σ w_a·w_b
// where d are the markers' displacements from rest in mesh space (mm), the symmetry sum runs
// over an ARKit shape's Left/Right pair and the opposition sum over shapes that undo each
// other (JawLeft/JawRight, MouthLeft/MouthRight, JawOpen/MouthClose, a side's smile and
// frown, brow down and brow up, blink and wide eyes, the eyes' look directions). The weights
// in mm² make each term comparable to the squared marker residual. With rigid_residual, six
// more unbounded unknowns (a small translation and rotation of all the markers, about their
// centroid) take up what the head band's pose leaves: a fraction of a degree of band noise
// moves the face markers by tenths of a millimetre, which the shapes would otherwise mimic
// (eyes looking, jaw forward). Shapes that move no
// marker by at least support_mm at weight 1 (the eyes, with no markers on the lids) are not
// solved and stay 0. Occluded markers leave the fit for that frame.
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <memory>
#include <string>
#include <vector>

#include "core/arkit.h"
#include "core/marker_frame.h"
#include "core/marker_layout.h"
#include "deform/face_binding.h"
#include "solve/box_qp.h"
#include "solve/rig.h"

namespace mofrag::solve {

/// The head's axes in mesh space for an up axis ('x', 'y' or 'z'), as columns: lateral
/// (the character's left), up, front (out of the face). 'y': x, y, z; 'z': x, z, −y;
/// 'x': z, x, y.
Eigen::Matrix3d head_axes(char up_axis);

/// Head motion relative to the rest pose, in the head's own frame.
struct HeadMotion {
    /// Yaw (about up), pitch (about lateral), roll (about front), radians, right-handed:
    /// rotation = Ry(yaw) · Rx(pitch) · Rz(roll) in (lateral, up, front) coordinates.
    Eigen::Vector3d ypr_rad = Eigen::Vector3d::Zero();
    /// Head position minus rest position, in the rest head's (lateral, up, front) axes, mm.
    Eigen::Vector3d translation_mm = Eigen::Vector3d::Zero();
};

/// The motion of `pose` relative to `rest` (both head/mesh space → capture space, mm).
/// axes: head_axes(). Never allocates.
HeadMotion head_motion(const Eigen::Isometry3d& rest, const Eigen::Isometry3d& pose,
                       const Eigen::Matrix3d& axes) noexcept;

/// Settings of the solver (penalty weights in mm², see the header comment).
struct SolverOptions {
    double temporal_mm2 = 2;     ///< pull towards the previous frame's weights
    double ridge_mm2 = 0.05;     ///< pull towards 0 (keeps nearly alike shapes from trading noise)
    double symmetry_mm2 = 0.5;   ///< pull a Left/Right pair towards each other
    double opposition_mm2 = 2;   ///< cost of two opposite shapes both active (product)
    double support_mm = 1.0;     ///< a shape moving no marker this far at weight 1 is not solved
    bool rigid_residual = true;  ///< also solve a small rigid motion of the markers (not output)
    Eigen::Matrix3d axes = Eigen::Matrix3d::Identity();  ///< head_axes() of the mesh
    BoxQpOptions qp;             ///< the bounded least-squares iteration
    bool valid(std::string* why) const;
};

/// Solves frames of one source layout against one rig through one binding. Per-frame
/// solve() never allocates, never throws.
class Solver {
public:
    /// `binding`: its mesh must have the rig's vertex count, its skin markers their vertices
    /// (bind_layout / bind::face_binding give both). `layout`: the source's markers (matched
    /// by name). Throws UsageError (bad options, a mesh of another vertex count, fewer than 3
    /// of the binding's skin markers in `layout`, no rig shape moving any marker).
    Solver(const Rig& rig, const deform::FaceBinding& binding, const MarkerLayout& layout,
           const SolverOptions& options = {});

    /// head: a frame of the source layout in head space (= the binding's mesh space, mm);
    /// pose: head space → capture space for the frame. Fills `out` (frame, time, weights,
    /// head motion relative to the rest pose: set_rest(), else the first frame's pose).
    /// With fewer than 3 skin markers placed the weights of the previous frame are kept and
    /// out->valid is false.
    void solve(const MarkerFrame& head, const Eigen::Isometry3d& pose, FaceWeights* out) noexcept;

    /// The rest pose head motion is measured from (head space → capture space).
    void set_rest(const Eigen::Isometry3d& rest) noexcept;
    /// Forgets the previous weights (next frame starts from 0) and the rest pose unless it was set.
    void reset() noexcept;

    /// ARKit indices of the solved shapes, in basis column order.
    const std::vector<int>& active_shapes() const { return active_; }
    /// 3·#markers × (#active + 6 with rigid_residual): the basis (mm per unit weight; the six
    /// rigid columns last); rows 3k..3k+2 are skin marker k of the binding.
    const Eigen::MatrixXd& basis() const { return B_; }
    /// Skin markers of the binding found in the source layout.
    int matched_markers() const { return matched_; }
    /// The last frame's box QP result.
    const BoxQpResult& last_qp() const { return last_; }
    const SolverOptions& options() const { return options_; }

private:
    SolverOptions options_;
    std::vector<int> active_;
    std::vector<int> rows_;          // per binding skin marker: source row (-1 absent)
    Positions rest_;                 // #markers × 3, mesh space
    std::shared_ptr<const deform::RetargetWarp> warp_;
    Eigen::MatrixXd B_, Q_, Qf_;     // basis; full normal matrix with penalties; this frame's
    Eigen::VectorXd c_, w_, prev_, lo_, hi_;
    BoxQpWorkspace ws_;
    std::vector<char> seen_;         // per binding skin marker, this frame
    Eigen::Isometry3d rest_pose_ = Eigen::Isometry3d::Identity();
    bool has_rest_ = false, rest_set_ = false;
    int matched_ = 0;
    BoxQpResult last_;
};

}  // namespace mofrag::solve
