#pragma once
#include <atomic>
#include <chrono>
#include <optional>

namespace mofrag {

/// Injected time source, seconds. Live code uses SteadyClock; replay and tests drive a
/// ManualClock from file time stamps so that a replayed session gives identical output.
class Clock {
public:
    virtual ~Clock() = default;
    virtual double now_s() const = 0;
    /// This clock's reading, s, at an instant of std::chrono::steady_clock (CLOCK_MONOTONIC on
    /// Linux: the clock of V4L2 buffer time stamps), for a clock that runs on it; std::nullopt
    /// for any other clock (manual, playback).
    virtual std::optional<double> at_steady(std::chrono::steady_clock::time_point) const { return std::nullopt; }
};

/// Monotonic wall time since construction.
class SteadyClock final : public Clock {
public:
    SteadyClock() : t0_(std::chrono::steady_clock::now()) {}
    double now_s() const override {
        return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0_).count();
    }
    std::optional<double> at_steady(std::chrono::steady_clock::time_point t) const override {
        return std::chrono::duration<double>(t - t0_).count();
    }
    /// The steady_clock instant this clock reads 0 at.
    std::chrono::steady_clock::time_point origin() const { return t0_; }

private:
    std::chrono::steady_clock::time_point t0_;
};

/// A clock that moves only when told to.
class ManualClock final : public Clock {
public:
    explicit ManualClock(double t = 0) : t_(t) {}
    double now_s() const override { return t_.load(); }
    void set(double t) { t_.store(t); }
    void advance(double dt) { t_.store(t_.load() + dt); }

private:
    std::atomic<double> t_;
};

/// A playback position that can be started, stopped, moved and sped up: what a take plays
/// along (the audio device's clock when there is sound, else wall time). Source seconds.
class PlaybackClock {
public:
    virtual ~PlaybackClock() = default;
    virtual void set_playing(bool playing) noexcept = 0;
    virtual void seek(double t_s) noexcept = 0;
    virtual void set_speed(double speed) noexcept = 0;
    virtual double position_s() const noexcept = 0;
};

}  // namespace mofrag
