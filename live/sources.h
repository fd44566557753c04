#pragma once
// Frame sources of the live path (core::FrameSource): a take played at its own rate on an
// injected clock or unpaced, a raw session log (.mfl) with its original timing or unpaced,
// a synthesis output folder, and the Vicon feed client (capture::ViconClient is one).
//
// Time stamps: a frame's source_time_s is its frame number / rate — exactly what the feed
// client computes — so a take, its session log and the same take served on a feed give the
// filter the same time steps; receive_time_s is the clock's time when the frame was handed out.
#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "capture/vicon_client.h"
#include "core/clock.h"
#include "core/frame_source.h"
#include "core/take.h"

namespace mofrag::live {

/// When frames are handed out.
struct Pacing {
    /// false: unpaced, every next() returns the next frame at once (as fast as the consumer
    /// takes them). true: frame k is due at origin + (its time − the first frame's time).
    bool paced = false;
    /// The clock pacing follows (must outlive the source); default steady. A ManualClock
    /// makes replay deterministic: next() returns nothing until the clock reaches the frame.
    const Clock* clock = nullptr;
    /// Clock time at which the first frame is due; std::nullopt = the clock's time at the
    /// first next().
    std::optional<double> origin_s;
    /// Sleep (at most max_wait_s per call) until the next frame is due; off for a manual clock.
    bool sleep = true;
    double max_wait_s = 0.005;
    /// The clock whose time stamps receive_time_s (must outlive the source); default the
    /// pacing clock. A monitor paces on the playback position but stamps wall time.
    const Clock* stamp_clock = nullptr;
};

/// When the next frame may go out, for a source with its own frame times.
class Pacer {
public:
    explicit Pacer(const Pacing& pacing);
    Pacer(const Pacer&) = delete;
    Pacer& operator=(const Pacer&) = delete;
    /// True when a frame t_rel seconds after the first one is due (always when unpaced);
    /// waits for it (at most max_wait_s) when the pacing may sleep.
    bool due(double t_rel);
    /// The receive time stamp of a frame handed out now.
    double stamp() const { return stamp_->now_s(); }

private:
    Pacing pacing_;
    SteadyClock own_clock_;
    const Clock* clock_;
    const Clock* stamp_;
    bool started_ = false;
    double origin_ = 0;
};

/// A take played as a stream.
class TakeSource final : public FrameSource {
public:
    /// Throws UsageError for a take without frames.
    TakeSource(Take take, Pacing pacing = {});
    const MarkerLayout& layout() const override { return take_.layout; }
    double rate_hz() const override { return rate_; }
    std::optional<MarkerFrame> next() override;
    /// The next frame whether or not it is due (a step while paused); std::nullopt at the end.
    std::optional<MarkerFrame> next_now();
    bool finished() const override { return row_ >= take_.frame_count(); }

    /// Row of the next frame handed out (0-based).
    std::int64_t position() const { return row_; }
    /// Moves to row `row` (clamped); paced sources keep their origin (frame k stays due at
    /// origin + its time), so seeking a playback clock and the source together stays in step.
    void seek(std::int64_t row);
    const Take& take() const { return take_; }

private:
    MarkerFrame hand_out();  // the frame at row_, stamped; advances
    Take take_;
    Pacer pacer_;
    double rate_ = 0;
    std::int64_t row_ = 0;
};

/// Counts of a session log read back.
struct SessionLogInfo {
    std::int64_t records = 0;       ///< records in the log
    std::int64_t frames = 0;        ///< frame packets decoded
    std::int64_t malformed = 0;     ///< packets that did not decode (skipped)
    bool truncated = false;         ///< the last record was cut short (a killed recording)
    std::string feed;               ///< the address it was recorded from
};

/// A raw session log (.mfl) replayed: its frame packets decoded as the feed client decodes
/// them, paced by their original receive times (relative to the first) or unpaced.
class SessionLogSource final : public FrameSource {
public:
    /// Throws IoError / FormatError (a log without frame packets).
    SessionLogSource(const std::filesystem::path& path, Pacing pacing = {});
    const MarkerLayout& layout() const override { return layout_; }
    double rate_hz() const override { return rate_; }
    std::optional<MarkerFrame> next() override;
    bool finished() const override { return next_ >= frames_.size(); }
    const SessionLogInfo& info() const { return info_; }

private:
    struct Timed {
        double time_s;
        MarkerFrame frame;
    };
    std::vector<Timed> frames_;
    MarkerLayout layout_;
    double rate_ = 0;
    SessionLogInfo info_;
    Pacer pacer_;
    size_t next_ = 0;
};

/// A take to play, with the audio that belongs to it.
struct TakeInput {
    Take take;
    std::filesystem::path path;                   ///< the take file
    std::optional<std::filesystem::path> audio;   ///< WAV beside it / in the folder
};

/// Reads INPUT: a take file (.c3d, .trc) or a synthesis output folder (its take file, and its
/// WAV). Throws IoError / FormatError / UsageError.
TakeInput load_take_input(const std::filesystem::path& input);

/// The feed client as a source: connects to HOST:PORT in the background, stamps frames with
/// `clock` (null: steady). `session_log`, when given, receives every packet (a raw log).
/// `feed_timeout_s`: see capture::ClientOptions (0: keep trying).
std::unique_ptr<capture::ViconClient> open_feed(const std::string& host, int port, const Clock* clock = nullptr,
                                                capture::SessionLogWriter* session_log = nullptr,
                                                std::function<void(const std::string&)> log = {},
                                                double feed_timeout_s = 0);

}  // namespace mofrag::live
