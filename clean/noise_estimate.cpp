#include "clean/noise_estimate.h"

#include <algorithm>
#include <cmath>

namespace mofrag::clean {

namespace {

constexpr double kLog2Min = -30.0;  // lowest bin edge, log2(mm²)
constexpr double kBinsPerOctave = 8.0;
// Median of the squared length of a 3-D standard Gaussian (chi-square, 3 degrees of freedom).
constexpr double kChi2Median3 = 2.36597;
// A third difference sums four samples: per-axis noise variance 1 + 9 + 9 + 1 = 20 σ².
constexpr double kThirdDifferenceGain = 20.0;
// Counts are halved past this total, so the estimate follows noise that changes over a
// long session while staying steady over seconds.
constexpr double kMaxTotal = 4.0e6;

}  // namespace

NoiseEstimator::NoiseEstimator(int markers) { resize(markers); }

void NoiseEstimator::resize(int markers) {
    const int old = static_cast<int>(run_.size());
    if (markers <= old) return;
    Eigen::MatrixX3d a = Eigen::MatrixX3d::Zero(markers, 3), b = a, c = a;
    if (old > 0) {
        a.topRows(old) = p1_;
        b.topRows(old) = p2_;
        c.topRows(old) = p3_;
    }
    p1_ = std::move(a);
    p2_ = std::move(b);
    p3_ = std::move(c);
    run_.resize(static_cast<size_t>(markers), 0);
}

void NoiseEstimator::reset() noexcept {
    std::fill(run_.begin(), run_.end(), 0);
    hist_.fill(0);
    total_ = 0;
    samples_ = 0;
}

void NoiseEstimator::add(const MarkerFrame& f, const std::vector<char>* skip) noexcept {
    const int n = std::min(f.size(), static_cast<int>(run_.size()));
    const int ns = skip ? std::min(n, static_cast<int>(skip->size())) : 0;
    for (int i = 0; i < n; ++i) {
        const auto si = static_cast<size_t>(i);
        const bool meas = f.state[si] == SampleState::Measured && !(i < ns && (*skip)[si]) && f.P.row(i).allFinite();
        if (!meas) {
            run_[si] = 0;
            continue;
        }
        if (run_[si] >= 3) {
            const double v = (f.P.row(i) - 3 * p1_.row(i) + 3 * p2_.row(i) - p3_.row(i)).squaredNorm();
            if (v > 0) {
                const double b = (std::log2(v) - kLog2Min) * kBinsPerOctave;
                const int k = std::clamp(static_cast<int>(b), 0, kBins - 1);
                hist_[static_cast<size_t>(k)] += 1;
                total_ += 1;
            } else {
                hist_[0] += 1;
                total_ += 1;
            }
            ++samples_;
        }
        p3_.row(i) = p2_.row(i);
        p2_.row(i) = p1_.row(i);
        p1_.row(i) = f.P.row(i);
        run_[si] = static_cast<signed char>(std::min(3, run_[si] + 1));
    }
    if (total_ > kMaxTotal) {
        for (double& h : hist_) h *= 0.5;
        total_ *= 0.5;
    }
}

std::optional<double> NoiseEstimator::sigma_mm(std::int64_t min_samples) const noexcept {
    if (samples_ < std::max<std::int64_t>(1, min_samples) || !(total_ > 0)) return std::nullopt;
    const double half = 0.5 * total_;
    double below = 0;
    for (int k = 0; k < kBins; ++k) {
        const double h = hist_[static_cast<size_t>(k)];
        if (below + h >= half && h > 0) {
            // Within the bin, the median sits where the count reaches half (linear in log2).
            const double frac = (half - below) / h;
            const double log2v = kLog2Min + (k + frac) / kBinsPerOctave;
            const double median = std::exp2(log2v);
            return std::sqrt(median / (kThirdDifferenceGain * kChi2Median3));
        }
        below += h;
    }
    return std::nullopt;
}

std::optional<double> measurement_sigma_estimate(const Take& take, const std::vector<int>& rows) {
    const int M = take.marker_count();
    NoiseEstimator e(M);
    std::vector<char> skip(static_cast<size_t>(M), rows.empty() ? 0 : 1);
    for (int r : rows)
        if (r >= 0 && r < M) skip[static_cast<size_t>(r)] = 0;
    for (const MarkerFrame& f : take.frames) e.add(f, &skip);
    return e.sigma_mm();
}

}  // namespace mofrag::clean
