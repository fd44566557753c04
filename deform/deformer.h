#pragma once
// The face deformers: BIDs (Bézier-triangle induced deformation, §5.2), plus the RBF and
// linear baselines. All three share one interface so a caller can switch with --method.
#include <Eigen/Core>
#include <array>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/marker_frame.h"
#include "core/marker_layout.h"
#include "core/mesh.h"

namespace mofrag::deform {

/// Which deformer make_deformer builds.
enum class Method { Bids, Rbf, Linear };

/// "bids", "rbf" or "linear".
std::string_view method_name(Method m);
/// Inverse of method_name; std::nullopt for an unknown name.
std::optional<Method> method_from_name(std::string_view name);

/// Set-up options shared by the deformers (defaults suit a 60–70-marker face layout in mm).
struct DeformOptions {
    /// Vertices farther than this (in median control-edge lengths, measured in the tangent
    /// plane beyond the control surface's boundary) start blending towards the rigid head motion.
    double falloff_start = 0.5;
    /// ... and are fully rigid beyond this many median control-edge lengths (> falloff_start).
    double falloff_end = 2.5;
    /// Projection: coarse samples per sub-patch edge (samples per patch = (n+1)(n+2)/2), ≥ 2.
    int projection_samples = 6;
    /// Projection: nearest coarse samples examined per vertex (their patches are candidates), ≥ 1.
    int projection_candidates = 24;
    /// Projection: Gauss–Newton iterations per candidate patch, ≥ 1.
    int newton_iterations = 25;
    /// Projection tie-break: a candidate's distance is scaled by 1 + w·(1 − cos θ)/2, θ the
    /// angle between the mesh vertex normal and the patch normal; 0 = distance only. ≥ 0.
    double orientation_weight = 1.0;
    /// Control triangulation built by Delaunay: peel boundary triangles with a domain angle
    /// below this (degrees) — the slivers along the convex hull. 0 keeps every triangle.
    double sliver_angle_deg = 12.0;
    /// rbf: polyharmonic exponent k of φ(r) = r^k (odd: 1 or 3).
    int rbf_exponent = 3;
    /// Threads for per-frame reconstruction (OpenMP); 0 = all available.
    int threads = 0;
    /// The markers are in head space (stabilised on the head; make_deformer of a FaceBinding
    /// whose jig rest is known sets it): what lies beyond the control surface falls off to the head
    /// held still (the identity) instead of to the rigid fit of the forehead / nose markers,
    /// which is not rigid on a face (a nose that rises with the upper lip turned the neck).
    /// BIDs and linear.
    bool head_space = false;
    /// The live face stage (live::Face): skin that folds over (a mesh triangle turned against
    /// its rest normal) has its displacement relaxed towards its neighbours' until it unfolds.
    /// Off by default: the relaxation switches on and off from one frame to the next (on the
    /// real take 243 of 3,000 frames had a vertex jump more than 3 × the markers' step + 1 mm
    /// because of it), it doubles the face's cost and does not change the error on the
    /// benchmark of random layouts (bench/deform_layouts.h).
    bool unfold = false;
    /// BIDs: each lip's vertices (deform::lip_sides) attach to their own lip's control
    /// triangles and their fall-off never averages the other lip's (the mouth is a hole in the
    /// surface). false: every vertex takes the nearest patch.
    bool lip_sides = true;
    /// BIDs, with lip_sides: a lip vertex whose nearest samples all lie on the other lip's
    /// patches is projected onto the best of every other patch (else it keeps the other lip's).
    bool other_lip_fallback = true;
    /// live::Face: the mouth's inside (skin behind the lips near the teeth) follows the head
    /// and the jaw (see live/face.h).
    bool mouth_inside = true;
    /// live::Face: the strip between the lips and the rigid inside is relaxed each frame.
    bool mouth_strip = true;
    /// make_deformer of a FaceBinding whose jig rest is known sets head_space.
    bool jig_head_space = true;

    /// False and the reason in *why for a bad value or combination.
    bool valid(std::string* why) const;
};

/// One cubic Bézier sub-patch of the BIDs control surface, as exported for checking.
struct SurfacePatch {
    int macro_triangle = 0;             ///< row of the control triangulation it belongs to
    int sub_patch = 0;                  ///< 0..2: corners c0 = macro corner s, c1 = corner s+1, c2 = centre
    std::array<int, 3> macro_markers{}; ///< marker rows of the macro triangle's corners 0, 1, 2
    /// 10 × 3 control points (mm), rows b300,b210,b201,b120,b111,b102,b030,b021,b012,b003
    /// (barycentric exponents of c0, c1, c2).
    Eigen::Matrix<double, 10, 3> control;
};

/// A mesh deformer driven by marker positions. Built once at rest; deform() runs per frame.
class Deformer {
public:
    virtual ~Deformer();
    /// markers: #markers × 3 mm (layout rows, same space as the rest markers); state: #markers.
    /// Markers without a usable position (see has_position) or with non-finite values hold
    /// their last valid position (the rest position before the first). V_out must be
    /// #vertices × 3 (resized once by the caller); receives the deformed mesh, mm.
    /// Never throws, never allocates, never writes NaN.
    virtual void deform(const Positions& markers, const std::vector<SampleState>& state,
                        Eigen::MatrixX3d& V_out) noexcept = 0;
    /// The method this deformer implements.
    virtual Method method() const = 0;
    /// #vertices of the driven mesh.
    virtual int vertex_count() const = 0;
    /// #markers expected by deform().
    virtual int marker_count() const = 0;
    /// The control surface of the last deform() call (the rest pose before the first), one
    /// entry per cubic sub-patch; empty for deformers without one (rbf, linear).
    virtual std::vector<SurfacePatch> control_surface() const { return {}; }
    /// The control triangulation used (#triangles × 3 marker rows); empty for rbf.
    virtual Eigen::MatrixX3i control_triangles() const { return {}; }
};

/// Builds a deformer for `neutral` (mm, the same space as rest_markers) driven by the markers
/// of `layout` whose rest positions are rest_markers (#markers × 3 mm). The control
/// triangulation comes from layout.triangles if given, else Delaunay (see triangulation.h).
/// Throws mofrag::Error with one clear line for bad input: a mesh with NaN or no faces,
/// collinear or non-finite markers, a triangulation that is invalid (naming the markers),
/// bad options.
std::unique_ptr<Deformer> make_deformer(Method method, const Mesh& neutral,
                                        const MarkerLayout& layout, const Positions& rest_markers,
                                        const DeformOptions& options = {});

}  // namespace mofrag::deform
