#pragma once
#include <Eigen/Core>
#include <optional>
#include <string>
#include <vector>

#include "core/marker_layout.h"
#include "core/progress.h"
#include "synth/synthesize.h"
#include "synth/unit_database.h"

namespace mofrag::synth {

/// Per-phone pose targets learnt from takes: the mean pose at each phone's middle, and a
/// Cohen–Massaro dominance strength per phone (phones whose pose varies little across
/// contexts — bilabials, labiodentals — dominate their neighbours).
class PhoneTargets {
public:
    /// Learns from `takes` (#frames × D each, phones tiled). Throws Error if no phone is seen.
    PhoneTargets(const std::vector<const CorpusTake*>& takes, double rate_hz);
    /// Per-phone viseme keyframes at phone middles, linearly interpolated (held before the
    /// first and after the last middle). #frames × D at n / rate s.
    Eigen::MatrixXd viseme(const std::vector<PhoneSegment>& phones, int frames, double rate_hz) const;
    /// Cohen–Massaro blending: x(t) = Σ_i D_i(t) T_i / Σ_i D_i(t), D_i(t) = α_p exp(−θ_i |t − c_i|),
    /// c_i the phone middle, θ_i = 2 / (duration_i + 40 ms). #frames × D.
    Eigen::MatrixXd dominance(const std::vector<PhoneSegment>& phones, int frames, double rate_hz) const;

private:
    std::vector<std::string> names_;
    std::vector<Eigen::VectorXd> pose_;
    std::vector<double> alpha_;
    Eigen::VectorXd neutral_;
    int find(const std::string& phone) const;
};

/// Accuracy of one method over a set of held-out takes (errors pooled over all frames).
struct MethodScore {
    double lve_rms_mm = 0;   ///< RMS over frames of the per-frame maximum lip-marker error
    double lve_mean_mm = 0;  ///< mean over frames of the same
    double rmse_mm = 0;      ///< per-marker RMS error over frames, averaged over markers
    double dtw_mm = 0;       ///< mean per-frame marker error along a DTW alignment (±0.25 s band)
    /// Mean over joins of the largest frame-to-frame velocity change inside the join's
    /// cross-fade, divided by the corpus's 95th percentile of that change over all frames
    /// (1 = as abrupt as the corpus's own top 5 % of frames). Absent for the baselines.
    std::optional<double> join_jump;
    int frames = 0, joins = 0;
};

/// Result of the leave-one-sentence-out evaluation.
struct EvalReport {
    int holdouts = 0;
    MethodScore greedy, viterbi, viseme, dominance;
    std::vector<std::string> skipped;  ///< held-out takes that could not be synthesised, with why
};

/// Options of evaluate_synthesis().
struct EvalOptions {
    std::string holdout = "all";  ///< "all" or one take name
    SynthOptions synth;           ///< base options (select is set per method)
    bool valid(std::string* why) const;
};

/// Leave-one-sentence-out: for each held-out take, a database of the other takes (every take
/// of the same phone sequence left out too) synthesises it with its own phone timing, and
/// the result and both baselines are compared with `truth[k]` (#frames × D, same frames as
/// take k; pass the takes themselves when there is no separate ground truth). Lip markers
/// are the lip_upper / lip_lower groups (all markers if none).
EvalReport evaluate_synthesis(const UnitDatabase& corpus, const std::vector<Eigen::MatrixXd>& truth,
                              const EvalOptions& options, Progress* progress = nullptr);

/// Dynamic-time-warping distance between two motions (#frames × D): mean over the path of
/// the mean per-marker Euclidean distance, within a band of `band` frames.
double dtw_error(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b, int band);

/// The report as the one-line JSON object of `mofrag eval synth --json`.
std::string eval_report_json(const EvalReport& report);

}  // namespace mofrag::synth
