#pragma once
// Dynamic time warping inside a band, for mapping a reference rendering onto a recording.
#include <Eigen/Core>
#include <vector>

namespace mofrag::align {

/// Allowed recording frames [lo, hi] (inclusive) for one reference frame.
struct BandRow {
    int lo = 0;
    int hi = 0;
};

/// Result of dtw_path.
struct WarpPath {
    /// For each reference frame, the mean recording frame it is matched to (#ref frames).
    std::vector<double> rec_of_ref;
    double cost_per_step = 0;  ///< total distance / path length
    bool ok = false;           ///< false: the band leaves no path from (0,0) to (R-1, Q-1)
};

/// Symmetric DTW (steps (1,0), (0,1), (1,1), the diagonal weighted 2) between `ref` (R × D) and
/// `rec` (Q × D) with Euclidean frame distance, restricted to `band` (R rows; each clipped to
/// [0, Q-1], lo nondecreasing is not required). Memory is the band's area.
WarpPath dtw_path(const Eigen::MatrixXf& ref, const Eigen::MatrixXf& rec, const std::vector<BandRow>& band);

}  // namespace mofrag::align
