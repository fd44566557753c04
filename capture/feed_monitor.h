#pragma once
// Live-feed statistics for `mofrag monitor` and `mofrag record`: achieved rate, drops,
// per-marker occlusion, inter-arrival jitter, round-trip latency.
#include <cstdint>
#include <string>
#include <vector>

#include "capture/vicon_client.h"
#include "core/marker_frame.h"
#include "core/marker_layout.h"

namespace mofrag::capture {

/// Summary of a stretch of feed.
struct FeedSummary {
    std::int64_t frames = 0;               ///< frames seen
    std::int64_t first_index = -1, last_index = -1;  ///< frame numbers
    double seconds = 0;                    ///< first to last receive time, s
    double rate_hz = 0;                    ///< achieved: (frames - 1) / seconds
    double source_rate_hz = 0;             ///< as the feed announces it
    ClientStats client;                    ///< counters of the client
    double interval_p50_ms = 0, interval_p99_ms = 0;  ///< receive interval, ms
    double jitter_p50_ms = 0, jitter_p99_ms = 0;      ///< |interval - 1 / source rate|, ms
    double latency_ms = 0;                 ///< one-way estimate: half the ping round trip, ms
    std::string first_timecode, last_timecode;         ///< "" when the feed has none
    std::vector<std::string> markers;      ///< layout names
    std::vector<double> occluded_percent;  ///< per marker, over frames seen
    int unlabeled_last = 0;                ///< unlabelled points in the last frame
};

/// Accumulates frames. Per-frame work is allocation-free once the layout stops growing.
class FeedMonitor {
public:
    /// Adds one frame (its receive_time_s stamps arrival).
    void add(const MarkerFrame& f, const MarkerLayout& layout);
    /// Summary so far, with the client's counters and rate.
    FeedSummary summary(const ClientStats& client, double source_rate_hz) const;

private:
    std::int64_t frames_ = 0, first_index_ = -1, last_index_ = -1;
    double first_t_ = 0, last_t_ = 0;
    std::vector<double> intervals_;
    std::vector<std::int64_t> occluded_;
    std::vector<std::string> names_;
    std::string first_tc_, last_tc_;
};

/// One-line human summary ("1200 frames, 119.9 Hz, 3 dropped, …").
std::string summary_line(const FeedSummary& s);
/// The summary as a JSON object (one line).
std::string summary_json(const FeedSummary& s);

}  // namespace mofrag::capture
