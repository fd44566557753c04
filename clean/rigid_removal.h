#pragma once
// Rigid head-motion removal: the head pose per frame from jig markers, refined by a robust
// (Huber, iteratively reweighted) least-squares fit over the face markers that move least,
// then every marker expressed in the head frame.
//
// Head frame: capture space at the reference frame. With pose T (head → capture) of the
// current frame, a marker at p (capture space) is at T⁻¹ p in head space, so a face that
// does not move relative to the head gives constant head-space positions.
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "core/marker_frame.h"
#include "core/take.h"

namespace mofrag::clean {

/// How the pose of a frame was obtained.
enum class PoseStatus : std::uint8_t {
    Jig,       ///< ≥ min_jig jig markers visible (refined by the stable face markers)
    Degraded,  ///< < min_jig jig markers, pose from the visible jig + stable markers (≥ 3)
    Held,      ///< too few markers: the last good pose is held
    None,      ///< no pose yet (no reference or never enough markers): output = input
};

/// Lower-case name of a status ("jig", "degraded", "held", "none").
const char* pose_status_name(PoseStatus s);

/// Rigid transform (no scale) minimising Σ wᵢ |T aᵢ − bᵢ|². a, b: 3 × k, same columns, mm;
/// w: k weights ≥ 0 (nullptr = all ones). Returns false for < 3 positive weights or a
/// degenerate (collinear) set. Never allocates. The out-parameter form of
/// mofrag::rigid_alignment (core/rigid_alignment.h), kept for the stabiliser's callers.
bool weighted_rigid_fit(const Eigen::Ref<const Eigen::Matrix3Xd>& a,
                        const Eigen::Ref<const Eigen::Matrix3Xd>& b, const double* w,
                        Eigen::Isometry3d* T) noexcept;

/// Settings of RigidStabilizer.
struct RigidOptions {
    std::vector<int> jig;     ///< rows of the rigid head markers (jig); ≥ 3 for a pose
    std::vector<int> stable;  ///< rows of face markers that move least (forehead, nose); may be empty
    int min_jig = 3;          ///< jig markers needed for a Jig pose (≥ 3)
    /// Weight of a stable face marker relative to a jig marker in the refinement (0 = jig only).
    double stable_weight = 0.5;
    double huber_mm = 0.5;    ///< Huber threshold on the fit residual, mm
    int irls_iterations = 3;  ///< reweighting passes after the first fit (0 = plain LS)
    /// Reject a pose whose weighted RMS residual exceeds this (mm) and hold the last one.
    double max_rms_mm = 10.0;
    /// > 0: rigid-body consistency gate. A jig (or stable) sample whose residual from the fit
    /// exceeds this many sigmas of that marker's own residual noise is an outlier: the jig
    /// fit keeps the largest consistent subset (all, or all but one or two: least trimmed
    /// squares) and outliers leave the fit. 0: every visible marker is used (Huber only).
    double gate_sigmas = 0;
    /// Floor of a marker's per-axis residual noise for the gate, mm (its running estimate
    /// grows above it for markers that are less rigid on the head).
    double gate_floor_mm = 0.3;

    bool valid(std::string* why) const;
};

/// Result of one frame of rigid removal.
struct RigidResult {
    Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();  ///< head → capture, mm
    PoseStatus status = PoseStatus::None;
    double rms_mm = 0;    ///< RMS residual of the markers used in the fit, mm (weighted by 0/1 use)
    double jig_rms_mm = 0;  ///< RMS residual of the visible jig markers alone, mm
    int jig_used = 0;     ///< jig markers visible in this frame
    int stable_used = 0;  ///< stable face markers used in the refinement
    int jig_outliers = 0; ///< visible jig markers left out by the consistency gate
};

/// Online rigid removal for one layout. The reference (head-space positions of the jig and
/// stable markers) is set explicitly or taken from the first frame that shows all of them
/// (or at least min_jig jig markers). Per-frame update() never allocates, never throws.
class RigidStabilizer {
public:
    static constexpr int kMaxFit = 64;  ///< jig + stable markers used at most

    RigidStabilizer() = default;
    /// `markers` rows; options must be valid() for that many rows.
    RigidStabilizer(int markers, const RigidOptions& options);

    /// Head-space reference positions of all rows (#markers × 3, mm) and which rows are
    /// known; rows outside jig ∪ stable are ignored.
    void set_reference(const Positions& P, const std::vector<SampleState>& state);
    /// True once a reference exists.
    bool has_reference() const { return has_reference_; }

    /// Estimates the pose of `in` (capture space) and writes `out` = in expressed in head
    /// space (same states). `out` must have in.size() rows.
    RigidResult update(const MarkerFrame& in, MarkerFrame* out) noexcept;
    /// Pose only (no output frame).
    RigidResult estimate(const MarkerFrame& in) noexcept;

    const RigidOptions& options() const { return options_; }
    /// Head-space reference rows (#markers × 3, mm; meaningful where reference_known()).
    const Positions& reference() const { return reference_; }
    bool reference_known(int row) const { return known_[static_cast<size_t>(row)] != 0; }
    /// True if the last estimate() left this jig / stable row out as inconsistent with the
    /// rigid fit (only with gate_sigmas > 0).
    bool outlier(int row) const { return outlier_[static_cast<size_t>(row)] != 0; }
    /// Running per-axis residual variance of a jig / stable row in the fit (mm²; the floor
    /// gate_floor_mm² until it has been fitted; only with gate_sigmas > 0).
    double residual_var(int row) const { return noise_var_[static_cast<size_t>(row)]; }

private:
    bool try_reference(const MarkerFrame& in) noexcept;
    int trim_jig(int jig) noexcept;
    void track_residual_noise(const Eigen::Isometry3d& T, int k) noexcept;

    RigidOptions options_;
    int markers_ = 0;
    bool has_reference_ = false;
    Positions reference_;
    std::vector<char> known_;
    Eigen::Isometry3d last_ = Eigen::Isometry3d::Identity();
    bool has_last_ = false;
    // Fit scratch (fixed capacity).
    Eigen::Matrix<double, 3, kMaxFit> a_, b_;
    std::array<double, kMaxFit> w_{}, base_w_{};
    std::array<int, kMaxFit> row_{};  // layout row of each fit column
    std::vector<double> noise_var_;   // per row: running per-axis residual variance, mm²
    Eigen::Isometry3d trim_all_fit_ = Eigen::Isometry3d::Identity();  // trim_jig's fit of the whole jig
    bool trim_all_kept_ = false;      // every jig sample passed: that fit is the jig-only fit
    std::vector<char> outlier_;       // per row: left out of the last fit
};

/// A band of this many markers or more defines the head on its own: face markers chosen
/// automatically as "stable" (the stillest ones) join the fit only for a smaller band, since
/// even the stillest face marker moves with expression and would carry it into head space.
constexpr int kJigAlone = 4;

/// Jig rows of a layout: the `jig` group if any, else markers whose names start with
/// "root", "jig" or "head" (case-insensitive). Empty if none.
std::vector<int> jig_rows_by_name(const MarkerLayout& layout);

/// Rows of the `count` markers (not in `exclude`) whose positions vary least relative to the
/// jig over the take (head-space standard deviation, mm), ignoring markers visible in
/// < half the frames. Needs a jig with ≥ 3 markers; empty otherwise.
std::vector<int> least_moving_rows(const Take& take, const std::vector<int>& jig, int count,
                                   const std::vector<int>& exclude = {});

/// Jig rows found by rigidity: the largest set (≥ 3) of markers whose pairwise distances vary
/// least over the take (standard deviation < tol_mm). Empty if none.
std::vector<int> rigid_set_by_distance(const Take& take, double tol_mm = 1.0);

/// Offline stabilisation summary.
struct StabilizeReport {
    std::vector<RigidResult> frames;  ///< per frame
    int reference_frame = -1;         ///< frame index used as reference (-1: none)
    std::int64_t jig_frames = 0, degraded_frames = 0, held_frames = 0, none_frames = 0;
    double rms_mean_mm = 0, rms_p95_mm = 0, rms_max_mm = 0;  ///< over frames with a pose
    double jig_rms_mean_mm = 0;  ///< jig-only residual RMS over frames with a Jig pose, mm
};

/// Offline: reference = the average head-space shape of jig + stable markers (Procrustes
/// over all frames that show every jig marker, starting from the first one), then every frame
/// expressed in head space in place. Throws UsageError when no frame has ≥ min_jig jig markers.
StabilizeReport stabilize_take(Take& take, const RigidOptions& options);

}  // namespace mofrag::clean
