#pragma once
// Offline cleaning of a whole take: NaN screening → Kalman gate + (RTS) smoothing → gap fill
// → optional rigid head-motion removal, with a report of what each stage did.
#include <cstdint>
#include <string>
#include <vector>

#include "clean/gap_fill.h"
#include "clean/kalman_filter.h"
#include "clean/rigid_removal.h"
#include "core/progress.h"
#include "core/take.h"

namespace mofrag::clean {

/// Temporal filter of the offline cleaner.
enum class FilterMode : std::uint8_t {
    None,    ///< no filtering and no gating
    Kalman,  ///< forward (online) filter + gate
    Rts,     ///< forward filter + gate, then Rauch–Tung–Striebel smoothing
};
/// "none", "kalman", "rts".
const char* filter_mode_name(FilterMode m);
std::optional<FilterMode> filter_mode_from_name(const std::string& name);

/// Kalman settings of the offline RTS smoother: constant acceleration, jerk noise 3e5 mm²/s⁵.
KalmanOptions rts_kalman_defaults();

struct CleanOptions;
/// Sets the filter mode and its default model / process noise: RTS as CleanOptions' own
/// defaults; Kalman (forward only, as online) the constant-velocity KalmanOptions defaults
/// with jig noise 200 mm²/s³.
void set_filter_defaults(CleanOptions& options, FilterMode mode);

/// Settings of clean(). The filter defaults are those of the RTS smoother (see
/// set_filter_defaults); with FilterMode::Kalman call set_filter_defaults first.
struct CleanOptions {
    FilterMode filter = FilterMode::Rts;
    /// Offline smoothing works best with a constant-acceleration model: the backward pass
    /// removes the lag that makes it noisy online (speech-rate ground truth: 73 % below the
    /// raw RMSE vs 68 % for constant velocity).
    KalmanOptions kalman = rts_kalman_defaults();
    /// Process noise for the jig markers (mm²/s³ or mm²/s⁵ as kalman.process_noise): they move
    /// with the head only, which is slower than the face; 0 = same as the face markers.
    double jig_process_noise = 2.0e3;
    GapFillOptions fill;          ///< method, max_gap, min_coverage, …; fill.rigid_rows default to the jig rows
    /// Markers by name never gap-filled nor used to fill others (known ghosts); added to
    /// fill.exclude_rows. They stay in the output with their own samples, filtered and
    /// stabilised like the rest so the take stays in one space. A name the take lacks is a
    /// UsageError.
    std::vector<std::string> exclude_names;
    bool stabilize = false;       ///< express the take in head space
    RigidOptions rigid;           ///< jig / stable rows (empty: resolved as below)
    /// Jig markers by name (overrides the layout); empty: the layout group jig, else names
    /// root* / jig* / head*, else the most rigid marker set (pairwise-distance variance).
    std::vector<std::string> jig_names;
    /// Stable face markers chosen by variance when the layout has no forehead / nose group and
    /// the band has fewer than kJigAlone markers.
    int auto_stable_count = 4;
    /// With stabilize: the filter's per-axis measurement noise is the camera's own, estimated
    /// from the take in head space (clean/noise_estimate.h, as the online chain does), never
    /// below noise_floor_mm; false: kalman.measurement_sigma_mm.
    bool estimate_noise = true;
    double noise_floor_mm = 0.02;  ///< lowest estimated noise used, mm

    bool valid(std::string* why) const;
};

/// Per-marker report of clean().
struct MarkerCleanStats {
    std::string name;
    std::int64_t measured = 0;     ///< samples with a measurement on entry
    std::int64_t nan_samples = 0;  ///< measured samples with NaN / inf coordinates (made occluded)
    std::int64_t rejected = 0;     ///< outliers rejected by the gate
    MarkerFillStats fill;          ///< gaps found / filled
};

/// What clean() did.
struct CleanReport {
    std::int64_t frames = 0;
    int markers = 0;
    double rate_hz = 0;
    std::string filter, fill;             ///< mode names used
    std::vector<MarkerCleanStats> per_marker;
    std::int64_t rejected = 0, nan_samples = 0;
    int gaps_found = 0, gaps_filled = 0;
    std::int64_t samples_filled = 0;
    /// Markers whose gaps were left as they were (excluded or below fill.min_coverage).
    std::vector<std::string> not_filled;
    double min_coverage = 0;               ///< fill.min_coverage used
    std::vector<std::string> jig, stable;  ///< names used for rigid removal
    std::string jig_source;                ///< "option", "layout", "names", "rigidity" or ""
    bool stabilized = false;
    StabilizeReport stabilize;             ///< when stabilized (frames omitted from JSON)
    /// After stabilisation: RMS distance of the jig markers from their mean head-space
    /// positions over all frames (mm): how still the head is once rigid motion is removed.
    double head_residual_rms_mm = 0;
    double measurement_sigma_mm = 0;       ///< per-axis measurement noise the filter used, mm
    std::vector<std::string> warnings;     ///< one line each
};

/// Output of clean().
struct CleanResult {
    Take take;
    CleanReport report;
};

/// Cleans a copy of `take`. Throws Error for a take with no frames or no valid sample,
/// UsageError for unknown --jig / --exclude names or stabilisation without ≥ 3 jig markers, Error when
/// the jig is never visible. `progress` (optional) counts 4 stages.
CleanResult clean(const Take& take, const CleanOptions& options, Progress* progress = nullptr);

/// Copies groups and vertices of `layout` onto the take's markers by name. Returns the names
/// of `layout` the take lacks.
std::vector<std::string> apply_layout(Take& take, const MarkerLayout& layout);

/// Jig rows of a take (see CleanOptions::jig_names); `source` receives how they were found.
/// Throws UsageError for a name the take lacks.
std::vector<int> resolve_jig_rows(const Take& take, const std::vector<std::string>& names, std::string* source);

/// The report as JSON (one object; per-marker entries, stage totals, rigid-fit summary).
std::string clean_report_json(const CleanReport& report, int indent = 2);

}  // namespace mofrag::clean
