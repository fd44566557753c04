#pragma once
// Plays frames of weights out in real time to the outputs of udp_out.h.
#include <cstdint>
#include <functional>
#include <span>
#include <string>
#include <vector>

#include "core/arkit.h"
#include "stream/udp_out.h"

namespace mofrag::stream {

/// Settings of play_weights.
struct PlayOptions {
    bool loop = false;  ///< start again after the last frame until stopped
    bool valid(std::string* why) const;
};

/// Time spent in the outputs' send() per frame (encode + send of every output).
struct LatencySummary {
    std::int64_t frames = 0;
    double p50_ms = 0, p99_ms = 0, max_ms = 0;
};

/// Distribution of per-frame latencies: 1 µs bins up to 50 ms (longer ones in the last bin).
class LatencyHistogram {
public:
    LatencyHistogram();
    void add(double seconds) noexcept;
    LatencySummary summary() const;

private:
    std::vector<std::int64_t> bins_;
    std::int64_t count_ = 0;
    double max_s_ = 0;
};

/// What play_weights did.
struct PlaySummary {
    std::int64_t frames = 0;   ///< frames sent to the outputs (all passes)
    int passes = 0;            ///< passes over the take (1 unless looping)
    double elapsed_s = 0;      ///< wall time from the first frame to the last
    double late_ms_max = 0;    ///< largest delay of a frame behind its due time, ms
    LatencySummary latency;
    bool stopped = false;      ///< `stop` ended the play early
};

/// Sends `frames` to every output at their own times (time_s relative to the first frame; a
/// loop's next pass follows one frame interval after the last frame and keeps the times, and
/// so Live Link's frame numbers, rising). `stop` is polled between frames; it may be empty.
/// Throws UsageError for bad options or an empty take.
PlaySummary play_weights(const std::vector<FaceWeights>& frames, const PlayOptions& options,
                         std::span<FaceOutput* const> outputs, const std::function<bool()>& stop = {});

}  // namespace mofrag::stream
