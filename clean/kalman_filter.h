#pragma once
// Per-marker Kalman filtering with Mahalanobis outlier gating and online gap prediction.
//
// The three axes of a marker share one motion model and isotropic measurement noise, so
// they are filtered as three independent 1-D filters that share one covariance matrix
// (n × n, n = 2 for constant velocity, 3 for constant acceleration). That keeps a step at a
// few dozen flops and makes the 3-D innovation test a scalar: d² = |ν|² / S.
#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "core/marker_frame.h"
#include "core/take.h"

namespace mofrag::clean {

/// Motion model of a marker.
enum class MotionModel : std::uint8_t {
    ConstantVelocity,      ///< state p, v; white acceleration noise
    ConstantAcceleration,  ///< state p, v, a; white jerk noise
};

/// Settings of the per-marker filter, gate and online gap predictor. Defaults are tuned for
/// 100–120 Hz optical facial capture (≈ 0.3 mm jitter, lips up to a few hundred mm/s).
struct KalmanOptions {
    MotionModel model = MotionModel::ConstantVelocity;
    double measurement_sigma_mm = 0.3;  ///< per-axis measurement noise, mm
    /// Spectral density of the white process noise: acceleration (CV, mm²/s³) or jerk
    /// (CA, mm²/s⁵). Larger follows faster motion, smaller smooths more.
    double process_noise = 2.0e3;
    /// Mahalanobis gate on the 3-D innovation, in sigmas (d = sqrt(νᵀS⁻¹ν)); 0 disables.
    double gate_sigmas = 6.0;
    /// The gate's innovation variance never assumes less per-axis measurement noise than this
    /// (mm; 0 = measurement_sigma_mm alone). With a measured camera noise far below the noise
    /// the gate was set for, the gain follows the measured noise while the gate keeps its
    /// width, so motion the model follows less closely is not taken for outliers.
    double gate_noise_floor_mm = 0;
    /// Online gate only (MarkerKalman): weight of the newest accepted innovation in the
    /// marker's recent normalised innovation power (d²/3 per axis, 1 when the motion model
    /// fits; an exponential average). While that power is above 1 (the marker accelerates
    /// more than process_noise allows, e.g. fast lips) the gate's innovation variance grows
    /// by the same factor, so motion that builds up over frames is followed, while a sample
    /// that jumps away from a track that fitted is still rejected. 0 = fixed gate.
    double gate_adapt = 0.5;
    /// After this many consecutive rejections the track restarts at the measurement (a
    /// marker that really moved, e.g. after a relabel); 0 never restarts.
    int reacquire_after = 4;
    /// Online: frames predicted through a gap (SampleState::Predicted) before giving up
    /// (then SampleState::Occluded and the track restarts at the next measurement).
    int max_predict_frames = 10;
    /// Lag of the fixed-lag smoother output, frames (0 = no smoothed output).
    int fixed_lag_frames = 0;
    /// Initial velocity sigma of a new track, mm/s.
    double initial_velocity_sigma_mm_s = 200.0;
    /// Initial acceleration sigma of a new track (CA only), mm/s².
    double initial_accel_sigma_mm_s2 = 5.0e3;
    /// Step used when time stamps are missing or not increasing, s (0 = 1/100 s).
    double default_dt_s = 0.01;

    /// False and a reason for a bad setting or combination.
    bool valid(std::string* why) const;
    /// State dimension per axis (2 or 3).
    int state_dim() const { return model == MotionModel::ConstantVelocity ? 2 : 3; }
};

/// What one filter step did with the measurement.
enum class StepResult : std::uint8_t {
    Updated,     ///< measurement accepted and fused
    Started,     ///< first measurement of a (re)started track
    Rejected,    ///< measurement failed the gate; output is the prediction
    Predicted,   ///< no measurement; output is the prediction (within max_predict_frames)
    Lost,        ///< no measurement and the gap is too long; output meaningless
    Reacquired,  ///< consecutive rejections exceeded reacquire_after; restarted here
};

/// Output of one step of MarkerKalman.
struct FilteredSample {
    Eigen::Vector3d p = Eigen::Vector3d::Zero();  ///< filtered position, mm, capture space
    Eigen::Vector3d v = Eigen::Vector3d::Zero();  ///< filtered velocity, mm/s
    SampleState state = SampleState::Occluded;    ///< Measured / Predicted / Rejected / Occluded
    StepResult result = StepResult::Lost;
    /// Mahalanobis distance of the innovation (sigmas), 0 when there was no update.
    double innovation_sigmas = 0;
    double position_sigma_mm = 0;  ///< sqrt of the per-axis position variance after the step
};

/// One marker's filter. Fixed-size storage: update() never allocates and never throws.
class MarkerKalman {
public:
    static constexpr int kMaxLag = 32;  ///< largest supported fixed_lag_frames

    /// options must be valid() (checked by the caller; invalid options are clamped).
    explicit MarkerKalman(const KalmanOptions& options = {});

    /// One step: `z` is the measurement (mm, capture space) or nullptr if occluded;
    /// dt_s the time since the previous step (≤ 0 → options.default_dt_s). `extra_var`
    /// (mm², per axis, ≥ 0): uncertainty of this measurement beyond measurement_sigma_mm
    /// (e.g. of the head pose that took it to head space); it widens the gate only, so the
    /// filter's smoothing stays that of its options.
    FilteredSample update(const Eigen::Vector3d* z, double dt_s, double extra_var = 0) noexcept;
    /// One step with a measurement judged wrong before the gate (a swapped label, a ghost,
    /// a head-band sample the rigid fit refused): the track coasts on its prediction as
    /// through a gap (Rejected while within max_predict_frames, then Lost), and the rejection
    /// does not count towards reacquire_after, so a track never restarts on such a sample.
    FilteredSample veto(double dt_s) noexcept;
    /// Where the next step expects the marker: predicted position (mm, same space as the
    /// measurements) and innovation variance S as the gate sees it (mm², per axis) for a step
    /// of dt_s.
    /// False when no track is running.
    bool predicted(double dt_s, Eigen::Vector3d* p, double* S) const noexcept;
    /// Restarts the track (the next measurement starts it).
    void reset() noexcept;
    /// Replaces the per-axis measurement noise (mm, > 0; e.g. an estimate of the camera's own
    /// noise, see clean/noise_estimate.h); the running track keeps its state.
    void set_measurement_sigma(double sigma_mm) noexcept;

    /// Fixed-lag smoothed position of the step `fixed_lag_frames` ago (mm, capture space);
    /// false if that step had no estimate (lost, before the start, or lag disabled).
    bool lagged(Eigen::Vector3d* p) const noexcept;
    /// True while a track is running (measured or predicted).
    bool tracking() const noexcept { return tracking_; }
    /// Number of measurements rejected by the gate so far.
    std::int64_t rejected_count() const noexcept { return rejected_; }
    const KalmanOptions& options() const noexcept { return options_; }

private:
    using Mat = Eigen::Matrix3d;                   // n × n used (top-left)
    using State = Eigen::Matrix3d;                 // rows: p, v, a; cols: x, y, z
    void start(const Eigen::Vector3d& z) noexcept;
    void transition(double dt, Mat* F, Mat* Q) const noexcept;
    void push_history(const Mat& F, bool valid, bool restart) noexcept;
    void smooth_lag() noexcept;

    KalmanOptions options_;
    int n_ = 2;
    State x_ = State::Zero();
    Mat P_ = Mat::Zero();
    bool tracking_ = false;
    int gap_ = 0;
    int consecutive_rejects_ = 0;
    std::int64_t rejected_ = 0;
    double innovation_power_ = 1;  // recent normalised innovation power (gate_adapt), ≥ 0

    // Fixed-lag history (ring of the last kMaxLag + 1 steps).
    struct Step {
        State xf, xp;  // filtered, predicted
        Mat Pf, Pp;
        Mat F;         // transition into this step
        bool valid = false;
        bool restart = false;  // track started at this step (do not smooth across)
    };
    std::array<Step, kMaxLag + 1> hist_{};
    int head_ = -1;  // index of the newest step
    int count_ = 0;
    Eigen::Vector3d lagged_p_ = Eigen::Vector3d::Zero();
    bool lagged_valid_ = false;
};

/// Counters of a filter bank (all markers), since construction or reset.
struct FilterCounts {
    std::int64_t measured = 0;   ///< measurements accepted
    std::int64_t rejected = 0;   ///< measurements rejected by the gate
    std::int64_t predicted = 0;  ///< samples predicted through gaps
    std::int64_t occluded = 0;   ///< samples with no estimate
    std::int64_t reacquired = 0; ///< track restarts after consecutive rejections
    std::int64_t vetoed = 0;     ///< measurements refused before the gate (included in rejected)
};

/// All markers of a layout: one MarkerKalman per row, buffers sized at construction.
class FilterBank {
public:
    FilterBank() = default;
    /// `markers` filters with `options` (must be valid()).
    FilterBank(int markers, const KalmanOptions& options);

    /// Filters frame `in` (rows = markers; Measured / Filled samples are measurements, all
    /// other states occluded) into `out` (same size; positions mm, capture space; states
    /// Measured (Filled where the input was filled), Predicted, Rejected (position =
    /// prediction) or Occluded).
    /// `innovation` (#markers, sigmas, 0 where no update) is written if non-null and sized.
    /// `veto` (optional, #markers, non-zero = refuse): measurements judged wrong before the
    /// gate (MarkerKalman::veto): Rejected (prediction) while the track lasts, else Occluded,
    /// and counted as rejected and vetoed.
    /// `in` and `out` must have size() == markers(); never allocates, never throws.
    /// `extra_var` (optional, #markers, mm² per axis): per-sample noise beyond
    /// measurement_sigma_mm (MarkerKalman::update).
    void update(const MarkerFrame& in, double dt_s, MarkerFrame* out,
                Eigen::VectorXf* innovation, const std::vector<char>* veto = nullptr,
                const Eigen::VectorXd* extra_var = nullptr) noexcept;
    /// MarkerKalman::predicted of one marker.
    bool predicted(int marker, double dt_s, Eigen::Vector3d* p, double* S) const noexcept {
        return filters_[static_cast<size_t>(marker)].predicted(dt_s, p, S);
    }
    /// Fixed-lag smoothed frame for the step fixed_lag_frames ago into `out` (same size;
    /// Measured where smoothed, Occluded otherwise). No-op when the lag is 0.
    void lagged(MarkerFrame* out) const noexcept;

    int markers() const { return static_cast<int>(filters_.size()); }
    const FilterCounts& counts() const { return counts_; }
    /// Per-marker number of gate rejections.
    std::int64_t rejected(int marker) const { return filters_[static_cast<size_t>(marker)].rejected_count(); }
    void reset() noexcept;
    /// MarkerKalman::set_measurement_sigma of every marker (and of markers added later).
    void set_measurement_sigma(double sigma_mm) noexcept;
    /// Per-axis measurement noise in use, mm.
    double measurement_sigma_mm() const { return options_.measurement_sigma_mm; }
    /// Grows to `markers` filters (allocates; not per-frame code).
    void resize(int markers);

private:
    KalmanOptions options_;
    std::vector<MarkerKalman> filters_;
    FilterCounts counts_;
};

/// Per-marker result of the offline filter.
struct OfflineFilterStats {
    std::vector<std::int64_t> rejected;  ///< #markers: measurements rejected by the gate
};

/// Offline: the forward filter + gate, then a Rauch–Tung–Striebel smoother over every
/// tracked stretch, in place. Rejected measurements become SampleState::Rejected (position
/// kept as it was measured); gaps are not filled (states other than Measured untouched).
/// `rts` false keeps the forward (online) estimate. Time step 1 / take.rate_hz. `rows`: the
/// markers to filter (empty = all); others are left as they are (their counts stay 0).
OfflineFilterStats filter_take(Take& take, const KalmanOptions& options, bool rts = true,
                               const std::vector<int>& rows = {});

}  // namespace mofrag::clean
