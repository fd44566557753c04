#pragma once
// Run statistics of the live path: latency histograms per stage (fixed memory, no allocation
// per sample) and a sink that counts rates, dropped frames, occlusion and filter outcomes.
#include <array>
#include <nlohmann/json.hpp>
#include <cstdint>
#include <string>
#include <vector>

#include "core/marker_layout.h"
#include "live/engine.h"

namespace mofrag::live {

/// Latency distribution with 1 µs bins up to 100 ms (and the exact maximum above). Adding a
/// sample never allocates.
class LatencyHistogram {
public:
    LatencyHistogram();
    void add(double seconds) noexcept;
    void clear() noexcept;
    std::int64_t count() const { return count_; }
    /// Quantile q ∈ [0, 1] in ms (to the bin: 1 µs); 0 with no samples.
    double quantile_ms(double q) const noexcept;
    double mean_ms() const { return count_ > 0 ? 1e3 * sum_s_ / static_cast<double>(count_) : 0; }
    double max_ms() const { return 1e3 * max_s_; }

private:
    static constexpr int kBins = 100000;
    std::vector<std::int64_t> bins_;  // sized once
    std::int64_t count_ = 0, overflow_ = 0;
    double sum_s_ = 0, max_s_ = 0;
};

/// p50 / p99 / mean / max of one stage, ms.
struct LatencySummary {
    std::int64_t count = 0;
    double p50_ms = 0, p99_ms = 0, mean_ms = 0, max_ms = 0;
};
LatencySummary summarize(const LatencyHistogram& h);

/// A count's rate over windows of at least half a second (a feed's measured frame rate for
/// the panels): update() with the running count, read the last full window's rate.
class RateMeter {
public:
    /// Returns the rate of the last completed window, per second (0 until one completes).
    double update(double now_s, std::int64_t count) noexcept {
        if (t0_ < 0) {
            t0_ = now_s;
            n0_ = count;
        } else if (now_s - t0_ >= 0.5) {
            rate_ = static_cast<double>(count - n0_) / (now_s - t0_);
            t0_ = now_s;
            n0_ = count;
        }
        return rate_;
    }

private:
    double t0_ = -1, rate_ = 0;
    std::int64_t n0_ = 0;
};

/// Everything a run reports.
struct RunReport {
    std::int64_t frames = 0;           ///< frames through the engine
    std::int64_t dropped = 0;          ///< frame numbers skipped by the source
    std::int64_t out_of_order = 0;     ///< frames numbered at or below the previous one
    std::int64_t face_frames = 0;      ///< frames the face was deformed for
    /// Frames whose marker count differed from the layout the engine was built for (a feed
    /// that grew: the extra markers were left out; one that shrank: padded as occluded).
    std::int64_t resized_frames = 0;
    double source_rate_hz = 0;         ///< frames per second of source time
    double nominal_rate_hz = 0;
    std::int64_t measured = 0, predicted = 0, rejected = 0, occluded = 0;  ///< samples after the filter
    std::int64_t pose_jig = 0, pose_degraded = 0, pose_held = 0, pose_none = 0;
    std::vector<std::string> markers;             ///< layout names
    std::vector<double> occluded_pct;             ///< per marker, raw samples occluded, %
    LatencySummary queue, pipeline, face, total;  ///< per stage (total: receive → face done)
};

/// Counts a run (a sink). Per frame it never allocates.
class StatsSink final : public Sink {
public:
    void begin(const Engine& engine) override;
    void frame(const EngineFrame& f) noexcept override;
    /// Frames received at or after `t_s` (receive time) count in the latency figures; earlier
    /// ones (queued while the face was being built) do not.
    void count_latency_from(double t_s) { latency_from_s_ = t_s; }
    RunReport report() const;
    void reset() noexcept;

private:
    std::vector<std::string> names_;
    std::vector<std::int64_t> occluded_;
    RunReport r_;
    LatencyHistogram queue_, pipeline_, face_, total_;
    std::int64_t last_index_ = 0;
    bool has_last_ = false;
    double first_t_ = 0, last_t_ = 0;
    double latency_from_s_ = -1e300;
    const Engine* engine_ = nullptr;
};

/// JSON forms (the one writer of run statistics: view, demo and check use these).
nlohmann::json to_json(const LatencySummary& s);
/// With `per_marker`, the occlusion of every marker too.
nlohmann::json to_json(const RunReport& r, bool per_marker = false);

}  // namespace mofrag::live
