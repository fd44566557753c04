#include "synth/warp.h"

#include <algorithm>
#include <string>

#include "core/error.h"

namespace mofrag::synth {

namespace {

double map_through(const std::vector<double>& from, const std::vector<double>& to, double t) noexcept {
    const size_t n = from.size();
    size_t k;  // piece index: [from[k], from[k+1]]
    if (t <= from[0]) k = 0;
    else if (t >= from[n - 1]) k = n - 2;
    else k = static_cast<size_t>(std::upper_bound(from.begin(), from.end(), t) - from.begin()) - 1;
    const double s = (to[k + 1] - to[k]) / (from[k + 1] - from[k]);
    // Exact at knots: interpolate from the nearer end of the piece.
    if (t == from[k + 1]) return to[k + 1];
    return to[k] + (t - from[k]) * s;
}

}  // namespace

TimeWarp::TimeWarp(std::vector<double> source_s, std::vector<double> target_s)
    : source_(std::move(source_s)), target_(std::move(target_s)) {
    if (source_.size() != target_.size() || source_.size() < 2)
        throw Error("time warp needs ≥ 2 matching knots, got " + std::to_string(source_.size()) + " and " +
                    std::to_string(target_.size()));
    for (size_t k = 1; k < source_.size(); ++k)
        if (!(source_[k] > source_[k - 1]) || !(target_[k] > target_[k - 1]))
            throw Error("time warp knots are not strictly increasing at knot " + std::to_string(k));
}

double TimeWarp::to_target(double t) const noexcept { return map_through(source_, target_, t); }
double TimeWarp::to_source(double t) const noexcept { return map_through(target_, source_, t); }

double TimeWarp::slope_at_source(double t) const noexcept {
    const size_t n = source_.size();
    size_t k;
    if (t <= source_[0]) k = 0;
    else if (t >= source_[n - 1]) k = n - 2;
    else k = static_cast<size_t>(std::upper_bound(source_.begin(), source_.end(), t) - source_.begin()) - 1;
    return (target_[k + 1] - target_[k]) / (source_[k + 1] - source_[k]);
}

}  // namespace mofrag::synth
