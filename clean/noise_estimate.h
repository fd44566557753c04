#pragma once
// The camera's own noise on marker positions, estimated from the data rather than assumed.
//
// For four consecutive measured samples of one marker, the third difference
// z(t) − 3 z(t−1) + 3 z(t−2) − z(t−3) is the motion's third difference plus noise of per-axis
// variance 20 σ² (white noise of σ per axis). At capture rates the motion's part is small
// (jerk × dt³), and pooled over every marker and frame the median of the squared length
// belongs to the still samples; the median of a 3-D Gaussian's squared length is 2.366 times
// its per-axis variance, so σ² ≈ median / (20 × 2.366). Motion can only raise the estimate
// (more smoothing), never lower it below the noise.
#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <optional>
#include <vector>

#include "core/marker_frame.h"
#include "core/take.h"

namespace mofrag::clean {

/// Running per-axis measurement-noise estimate over a stream of frames (any one space: head
/// space is best, where only the face moves). A histogram of the squared third differences
/// (1/8 octave bins); add() never allocates and never throws.
class NoiseEstimator {
public:
    static constexpr int kBins = 400;  ///< 1/8-octave bins of |Δ³z|² from 2⁻³⁰ to 2²⁰ mm²

    NoiseEstimator() = default;
    /// `markers` rows (a frame with more rows has its extra rows ignored until resize()).
    explicit NoiseEstimator(int markers);
    /// Grows to `markers` rows (allocates; not per-frame code).
    void resize(int markers);

    /// Adds the Measured samples of `f` (positions mm). `skip` (optional, #rows, non-zero =
    /// not a measurement of this marker: a refused sample) breaks that marker's run.
    void add(const MarkerFrame& f, const std::vector<char>* skip = nullptr) noexcept;
    /// Per-axis noise sigma, mm; std::nullopt before `min_samples` third differences.
    std::optional<double> sigma_mm(std::int64_t min_samples = 1000) const noexcept;
    /// Third differences counted so far.
    std::int64_t samples() const noexcept { return samples_; }
    /// Forgets everything (the runs restart).
    void reset() noexcept;

private:
    Eigen::MatrixX3d p1_, p2_, p3_;  // each row's previous three samples (t−1, t−2, t−3)
    std::vector<signed char> run_;   // consecutive Measured samples of each row, capped at 3
    std::array<double, kBins> hist_{};
    double total_ = 0;
    std::int64_t samples_ = 0;
};

/// Per-axis measurement noise of a whole take (mm) over `rows` (empty = all) by the same
/// estimate as NoiseEstimator; std::nullopt when the take has fewer than 1000 third
/// differences.
std::optional<double> measurement_sigma_estimate(const Take& take, const std::vector<int>& rows = {});

}  // namespace mofrag::clean
