#pragma once
// The online cleaning chain: FrameSource → Kalman filter (+ Mahalanobis gate, + online gap
// prediction) → rigid head-motion removal → sinks.
//
// Threading: run() pulls frames from the source on the calling thread and calls every sink
// synchronously on that thread with a PipelineFrame that stays valid only during the call
// (copy what you keep; a viewer should copy into its own snapshot). stop() may be called from
// any thread. process() is the per-frame step: noexcept, and it allocates only when the
// source's layout grows.
//
// Frames: `raw` and `filtered` are in capture space, `stabilized` in head space (capture
// space at the rigid reference frame; see clean/rigid_removal.h). All positions mm.
//
// With a head band (≥ 3 jig rows) and both stages on, the head pose comes first: a rigid fit
// of the raw band samples to the band's reference shape, with a rigid-body consistency gate
// (least trimmed squares: a band sample far from where the others put it leaves the fit and
// is rejected). The raw markers are then taken to head space with that pose, and the Kalman
// filter, gate and gap prediction run there, where only the face moves: fast head motion can
// never make a sample look like an outlier. Before that filter, a sample that lands where
// another marker is expected (a ghost on a real marker, or two labels exchanged) is refused
// and counted. `filtered` is the head-space estimate posed back into capture space. Without
// a band the filter runs in capture space and the rigid stage follows it.
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <atomic>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "clean/kalman_filter.h"
#include "clean/noise_estimate.h"
#include "clean/rigid_removal.h"
#include "core/clock.h"
#include "core/frame_source.h"
#include "core/marker_frame.h"
#include "core/marker_layout.h"

namespace mofrag::clean {

/// Settings of the online chain.
struct PipelineOptions {
    bool filter = true;        ///< run the Kalman filter + gate + gap prediction (false: pass through)
    KalmanOptions kalman;      ///< filter, gate and gap prediction settings
    bool stabilize = true;     ///< run rigid removal
    /// Rigid removal settings. Empty `rigid.jig`: jig rows come from the layout (group jig,
    /// else names root* / jig* / head*); empty `rigid.stable`: layout groups forehead + nose.
    RigidOptions rigid;
    /// When neither `rigid.stable` nor the layout names stable markers and the band has fewer
    /// than kJigAlone markers (clean/rigid_removal.h): after
    /// `auto_stable_frames` frames with a jig pose, the `auto_stable_count` markers whose
    /// head-space positions varied least (standard deviation, visible in ≥ half of those
    /// frames) join the fit as stable markers, with their mean head-space positions as
    /// reference (so head space does not move). 0 = never.
    int auto_stable_count = 4;
    int auto_stable_frames = 100;
    /// Head-space chain: the filter's per-axis measurement noise is the camera's own,
    /// estimated from the stream (clean/noise_estimate.h), never below `noise_floor_mm`;
    /// kalman.measurement_sigma_mm until the estimate has enough samples. false: always
    /// kalman.measurement_sigma_mm.
    bool estimate_noise = true;
    double noise_floor_mm = 0.02;  ///< lowest estimated noise used, mm
    bool realtime = false;     ///< run(): pace frames at their source time stamps (else as fast as possible)
    double speed = 1.0;        ///< realtime pace factor (2 = twice as fast)
    std::int64_t max_frames = 0;  ///< run(): stop after this many frames (0 = until the source ends)

    bool valid(std::string* why) const;
};

/// Per-frame counts of sample states after the filter stage.
struct StageCounts {
    int measured = 0;   ///< accepted measurements
    int predicted = 0;  ///< predicted through a gap
    int rejected = 0;   ///< rejected this frame (gate, band consistency, ghosts and swaps)
    int occluded = 0;   ///< no estimate
    int ghosts = 0;     ///< samples refused as landing on another marker's place (in rejected)
    int swaps = 0;      ///< samples refused as one of two exchanged labels (in rejected)
    int band_outliers = 0;  ///< head-band samples refused by the rigid consistency gate (in rejected)
};

/// Everything the chain knows about one frame; what a viewer displays. Row i of every
/// per-marker array is marker i of Pipeline::layout().
struct PipelineFrame {
    std::int64_t sequence = 0;   ///< frames processed before this one (0-based)
    MarkerFrame raw;             ///< as received from the source, capture space
    MarkerFrame filtered;        ///< after filter / gate / gap prediction, capture space
    /// `filtered` in head space; equals `filtered` when stabilisation is off or there is no
    /// pose yet (pose_status None).
    MarkerFrame stabilized;
    /// Fixed-lag smoothed frame, capture space, for source frame raw.index − lag (only when
    /// kalman.fixed_lag_frames > 0 and lagged_valid).
    MarkerFrame lagged;
    bool lagged_valid = false;
    /// `lagged` in head space, posed by its own rigid fit on the smoothed jig / stable
    /// markers (same head space as `stabilized`); valid with lagged_valid and a pose.
    MarkerFrame lagged_stabilized;
    PoseStatus lagged_pose_status = PoseStatus::None;
    double lagged_rigid_rms_mm = 0;  ///< RMS residual of the lagged frame's rigid fit, mm
    Eigen::Isometry3d head_pose = Eigen::Isometry3d::Identity();  ///< head → capture, mm
    PoseStatus pose_status = PoseStatus::None;
    double rigid_rms_mm = 0;   ///< RMS residual of the rigid fit (jig + stable markers), mm
    double jig_rms_mm = 0;     ///< RMS residual of the jig markers alone, mm
    int jig_used = 0;          ///< jig markers visible in this frame
    int stable_used = 0;       ///< stable face markers used in the fit
    /// #markers: Mahalanobis distance of each marker's innovation (sigmas); 0 where no
    /// measurement was fused (occluded / filter off). Rejected markers show their large value.
    Eigen::VectorXf innovation_sigmas;
    StageCounts counts;        ///< this frame
    FilterCounts totals;       ///< since the pipeline started
    std::int64_t ghosts_total = 0, swaps_total = 0, band_outliers_total = 0;  ///< since the start
    double dt_s = 0;           ///< time step used by the filter, s
    double measurement_sigma_mm = 0;  ///< per-axis measurement noise the filter used, mm
    double process_time_s = 0; ///< wall time spent in process() for this frame, s
};

/// A consumer of pipeline frames (called synchronously, see the threading note above).
using FrameSink = std::function<void(const PipelineFrame&)>;

/// Summary of a run().
struct PipelineSummary {
    std::int64_t frames = 0;          ///< frames processed
    FilterCounts totals;              ///< filter counters at the end
    std::int64_t pose_jig = 0, pose_degraded = 0, pose_held = 0, pose_none = 0;  ///< frames by pose status
    double rigid_rms_mean_mm = 0;     ///< mean rigid_rms_mm over frames with a pose
    double process_mean_us = 0;       ///< mean process() time, µs
    double process_max_us = 0;        ///< longest process() time, µs
};

/// The online chain for one layout.
class Pipeline {
public:
    /// Throws UsageError for invalid options or rows outside the layout. `clock` (optional,
    /// must outlive the pipeline) paces realtime runs and times process(); default steady.
    Pipeline(const MarkerLayout& layout, const PipelineOptions& options, const Clock* clock = nullptr);

    /// Adds a sink; call before run().
    void add_sink(FrameSink sink);
    /// One frame through every stage (no sinks called). `in` rows follow layout(); a larger
    /// frame grows the chain. Returns the pipeline's frame buffer (valid until the next call).
    const PipelineFrame& process(const MarkerFrame& in) noexcept;
    /// Pulls frames until the source ends, max_frames, or stop(); calls the sinks per frame.
    PipelineSummary run(FrameSource& source);
    /// Asks run() to return after the current frame (any thread).
    void stop() { stop_.store(true); }

    /// Sets the head-space reference explicitly (else the first frame with the jig visible).
    void set_reference(const Positions& P, const std::vector<SampleState>& state);
    /// Restarts filters and pose (keeps options and reference).
    void reset() noexcept;

    const MarkerLayout& layout() const { return layout_; }
    const PipelineOptions& options() const { return options_; }
    /// Rows used as jig / stable markers (after layout defaults were applied).
    const std::vector<int>& jig_rows() const { return options_.rigid.jig; }
    const std::vector<int>& stable_rows() const { return options_.rigid.stable; }
    const FilterBank& filters() const { return filters_; }

private:
    void resize(int markers);
    void accumulate_stable_candidates() noexcept;
    void choose_stable_rows() noexcept;
    void process_head_space(double dt) noexcept;
    void screen_labels(double dt) noexcept;
    void pose_variance(PoseStatus status) noexcept;

    MarkerLayout layout_;
    PipelineOptions options_;
    const Clock* clock_ = nullptr;
    SteadyClock own_clock_;
    FilterBank filters_;
    NoiseEstimator noise_;
    int noise_wait_ = 0;  // frames until the filters take the next noise estimate
    RigidStabilizer rigid_;
    RigidStabilizer rigid_lagged_;       ///< pose of the fixed-lag frames
    bool lagged_has_reference_ = false;
    std::vector<SampleState> ref_state_;  ///< scratch for handing the reference on
    // Automatic stable-marker choice: head-space sums over the first jig-posed frames.
    bool auto_stable_ = false;
    int auto_seen_ = 0;
    Eigen::MatrixX3d auto_sum_, auto_sq_;
    Eigen::VectorXi auto_n_;
    std::vector<FrameSink> sinks_;
    // Head-space chain (band present): measurements in head space, refusals, predictions,
    // and the poses of the last fixed_lag_frames + 1 frames for the lagged output.
    bool head_space_ = false;
    MarkerFrame head_in_;
    std::vector<char> veto_;
    std::vector<signed char> kind_;  // per row: why refused (0 none, 1 band, 2 ghost, 3 swap)
    Eigen::MatrixX3d pred_;
    Eigen::VectorXd pred_S_;
    Eigen::VectorXd pose_var_;  // per row: per-axis variance the pose adds in head space, mm²
    std::vector<char> pred_ok_;
    Eigen::VectorXi claims_;
    struct PoseRecord {
        Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
        PoseStatus status = PoseStatus::None;
        double rms_mm = 0;
    };
    std::vector<PoseRecord> pose_ring_;
    PipelineFrame frame_;
    std::int64_t sequence_ = 0;
    double last_time_s_ = 0;
    bool has_last_time_ = false;
    std::atomic<bool> stop_{false};
};

}  // namespace mofrag::clean
