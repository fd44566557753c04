#pragma once
#include <vector>

namespace mofrag::synth {

/// Piecewise-linear, strictly increasing time map through knots (source_s[k] → target_s[k]),
/// extended beyond the first and last knot with the slope of the first / last piece, so a
/// fragment's context frames keep their local speed. Knots: ≥ 2, strictly increasing in both.
class TimeWarp {
public:
    TimeWarp() = default;
    /// Throws mofrag::Error if the knots are not strictly increasing or fewer than 2.
    TimeWarp(std::vector<double> source_s, std::vector<double> target_s);

    /// Target time (s) of source time t (s).
    double to_target(double t) const noexcept;
    /// Source time (s) of target time t (s): the inverse map.
    double to_source(double t) const noexcept;
    /// d(target)/d(source) at source time t: > 1 means the fragment is slowed down.
    double slope_at_source(double t) const noexcept;

    const std::vector<double>& source_knots() const { return source_; }
    const std::vector<double>& target_knots() const { return target_; }

private:
    std::vector<double> source_, target_;
};

}  // namespace mofrag::synth
