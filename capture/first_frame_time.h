#pragma once
// When a take's first frame happened on the clock its frames were received on. Receive
// times are late by the network's and the machine's delay, never early: each frame of the
// take's first second places the first frame at receive − (number − first) / rate, and the
// earliest of those is kept (a first packet held up by the connection does not shift the
// take's timeline). Only the first second counts, so the drift between the server's clock
// and this one does not add in. `record`, `session` and the monitor's recordings use it to
// put a reference video (stamped on the same clock) beside the take.
#include <cstdint>
#include <optional>

namespace mofrag::capture {

class FirstFrameTime {
public:
    /// window_s: how much of the take's start counts, s (> 0).
    explicit FirstFrameTime(double window_s = 1.0) : window_s_(window_s) {}
    /// Forgets the take: the next add() is a new take's first frame.
    void reset() noexcept;
    /// A frame of the take, in arrival order: its frame number, receive time (s on the clock)
    /// and the feed's rate (Hz). The first call fixes the take's first frame; frames numbered
    /// before it, frames after the window and calls with a rate ≤ 0 change nothing.
    void add(std::int64_t number, double receive_s, double rate_hz) noexcept;
    /// The first frame's clock time, s; std::nullopt before any frame.
    std::optional<double> time_s() const noexcept { return time_s_; }
    /// The take's first frame number; std::nullopt before any frame.
    std::optional<std::int64_t> first() const noexcept { return first_; }

private:
    double window_s_;
    std::optional<std::int64_t> first_;
    std::optional<double> time_s_;
};

}  // namespace mofrag::capture
