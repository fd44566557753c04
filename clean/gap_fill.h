#pragma once
// Offline gap filling of a whole take.
//
// Two fills and an automatic choice per gap:
// - DCT: penalised least squares with a DCT-diagonalised second-difference penalty, in the
//   manner of Garcia's DCT-PLS (Comput. Stat. Data Anal. 2010): over a window around the gap,
//   minimise Σ wₜ |yₜ − zₜ|² + s |D y|² (w = 0 in gaps), one marker at a time.
// - PCA: the marker's coordinates regressed on the principal components of the markers that
//   are visible through the gap (Gløersen & Federolf, J. Biomech. 2016), in head space when
//   jig rows are given, then blended into the data at the gap ends by a linear offset ramp.
// - Auto: per gap, both are tried on stretches of the same marker next to the gap that are
//   hidden on purpose (cross-validation); the two fills are blended with weights 1 / error²
//   (the clearly worse one, error > 3× the other, is dropped).
// Every filled sample is SampleState::Filled.
//
// Only markers with enough data are filled: one seen in fewer than min_coverage of the frames
// (a ghost, a marker that fell off) would be mostly invented, so its gaps stay Occluded; the
// same holds for the rows the caller excludes. Neither kind is used as a PCA donor.
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "core/take.h"

namespace mofrag::clean {

/// Gap-filling method.
enum class FillMethod : std::uint8_t { None, Dct, Pca, Auto };

/// "none", "dct", "pca", "auto".
const char* fill_method_name(FillMethod m);
/// Inverse of fill_method_name; std::nullopt for an unknown name.
std::optional<FillMethod> fill_method_from_name(const std::string& name);

/// Settings of the offline gap filler.
struct GapFillOptions {
    FillMethod method = FillMethod::Auto;
    int max_gap = 100;          ///< longest gap filled, frames; longer gaps stay Occluded
    bool fill_edges = true;     ///< fill gaps touching the first / last frame (PCA only)
    // DCT-PLS
    double dct_cutoff_hz = 20;  ///< half-power frequency of the smoother on the data around the gap, Hz
    int dct_context = 0;        ///< frames of data each side of the gap (0: max(len, 20), ≤ 100)
    // PCA
    double pca_variance = 0.995;  ///< fraction of the donors' variance kept
    int pca_max_components = 24;  ///< upper bound on kept components
    int pca_window = 1000;        ///< training frames each side of the gap (0: whole take)
    int pca_min_train = 40;       ///< fewest complete training frames
    std::vector<int> rigid_rows;  ///< jig rows: PCA works in head space when ≥ 3 are visible
    // Auto
    int cv_trials = 2;          ///< hidden stretches tried next to each gap
    // Which markers
    /// Fewest frames with a position, as a fraction of the take's frames, for a marker to be
    /// filled (0: every marker). The default, one half, fills a marker only where it is seen
    /// more often than not: below that its gaps are longer than its data, and a marker seen
    /// in a few scattered frames (a ghost) would be filled along whatever path the smoother
    /// draws between them, often onto a neighbour's.
    double min_coverage = 0.5;
    std::vector<int> exclude_rows;  ///< rows never filled nor used as donors (known ghosts)

    bool valid(std::string* why) const;
};

/// A run of frames without a position for one marker.
struct Gap {
    int marker = 0;
    int start = 0;   ///< first missing frame (0-based)
    int length = 0;  ///< frames
};

/// Runs of samples without a position (Occluded, Rejected) of one marker, in frame order.
std::vector<Gap> find_gaps(const Take& take, int marker);

/// Why a marker's gaps were not filled at all.
enum class FillSkip : std::uint8_t {
    None,         ///< not skipped
    Excluded,     ///< in GapFillOptions::exclude_rows
    LowCoverage,  ///< fewer frames with a position than GapFillOptions::min_coverage
};
/// "", "excluded", "coverage".
const char* fill_skip_name(FillSkip s);

/// Per-marker fill statistics.
struct MarkerFillStats {
    double coverage = 0;                 ///< fraction of frames with a position on entry
    FillSkip skipped = FillSkip::None;   ///< gaps_found counted, none filled
    int gaps_found = 0;
    int gaps_filled = 0;
    std::int64_t samples_missing = 0;
    std::int64_t samples_filled = 0;
    int filled_dct = 0, filled_pca = 0;  ///< gaps filled by each method
    int too_long = 0;                    ///< gaps longer than max_gap
    int unfillable = 0;                  ///< no method could fill (no donors, edge gap, …)
};

/// Summary of fill_gaps.
struct GapFillReport {
    std::vector<MarkerFillStats> markers;  ///< #markers
    int gaps_found = 0, gaps_filled = 0;
    std::int64_t samples_filled = 0;
};

/// Fills the gaps of a take in place (see the header comment). Gaps are estimated from the
/// samples that had a position on entry (filled samples are never used as data).
GapFillReport fill_gaps(Take& take, const GapFillOptions& options);

/// The machinery of fill_gaps on a fixed copy of a take, for evaluation: hide samples,
/// estimate them with one method, compare.
class GapFiller {
public:
    /// Copies the positions and validity of `take`; options must be valid().
    GapFiller(const Take& take, const GapFillOptions& options);

    /// Marks [start, start + length) of `marker` missing (hide) or present again (restore).
    void hide(const Gap& gap);
    void restore(const Gap& gap);
    bool valid(int frame, int marker) const { return valid_(frame, marker) != 0; }

    /// Estimate of the gap's positions with `method` (Dct, Pca, or Auto): length × 3, mm,
    /// capture space; std::nullopt when the method cannot fill this gap. `chosen` receives the
    /// method Auto weighted most.
    std::optional<Eigen::MatrixX3d> estimate(const Gap& gap, FillMethod method,
                                             FillMethod* chosen = nullptr);

    int frames() const { return T_; }
    int markers() const { return M_; }
    /// Capture-space position of a sample as copied (mm).
    Eigen::Vector3d position(int frame, int marker) const;

private:
    std::optional<Eigen::MatrixX3d> dct(const Gap& g) const;
    std::optional<Eigen::MatrixX3d> pca(const Gap& g) const;
    struct Choice {
        double err_dct = 0, err_pca = 0;  // mean CV error, mm (inf: method failed)
        int trials = 0;
    };
    Choice choose(const Gap& g);
    bool head_pose_through(int a, int b) const;

    GapFillOptions o_;
    int T_ = 0, M_ = 0;
    double rate_ = 100;
    Eigen::MatrixXd cap_;   // T × 3M, capture space
    Eigen::MatrixXd head_;  // T × 3M, head space (frames with a pose)
    Eigen::Matrix<char, Eigen::Dynamic, Eigen::Dynamic> valid_;  // T × M
    std::vector<char> donor_;                                     // M: may serve as PCA donor
    std::vector<char> has_pose_;                                  // T
    std::vector<Eigen::Isometry3d> pose_;                         // T: head → capture
};

}  // namespace mofrag::clean
