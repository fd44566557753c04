#pragma once
// Audio capture from an ALSA PCM on a background thread: 16-bit PCM at a given rate and
// channel count, every period stamped on an injected clock (the same clock the feed client
// stamps frames with), so that the audio/motion offset of a take can be measured.
//
// Stamps: the first sample of a period is stamped at (time the read returned) − (samples
// read + samples still queued in the device) / rate, which is when the device captured it.
// A device that delivers faster than real time (ALSA's `file` plugin over the `null` PCM,
// which plays a raw file as a microphone) is read at its nominal rate instead: no sample is
// handed out before start + its index / rate, and that is its stamp.
#include <atomic>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "core/clock.h"
#include "core/take.h"

namespace mofrag::capture {

/// Capture settings.
struct AudioCaptureOptions {
    std::string device = "default";  ///< ALSA PCM name
    int rate = 48000;                ///< sample frames per second asked of the device
    int channels = 1;
    double period_s = 0.01;          ///< read size
    double buffer_s = 0.5;           ///< device buffer
    bool valid(std::string* why) const;
};

/// A run of samples read in one go: sample frame `first` of the capture was captured at
/// clock time `time_s`.
struct AudioStamp {
    std::int64_t first = 0;
    double time_s = 0;
};

/// Counters.
struct AudioCaptureStats {
    std::int64_t frames = 0;      ///< sample frames captured
    std::int64_t periods = 0;     ///< reads
    std::int64_t overruns = 0;    ///< device overruns recovered (samples were lost there)
    std::int64_t lost_frames = 0; ///< sample frames estimated lost in overruns
    bool paced = false;           ///< the device delivered faster than real time and was paced
};

/// The capture. Samples accumulate in memory from start() until the object is destroyed.
class AudioCapture {
public:
    /// Opens and configures the device (not yet started). `clock` must outlive the capture;
    /// null: steady. Throws UsageError (options), Error "audio device 'NAME': …" naming the
    /// device and the reason it cannot capture.
    explicit AudioCapture(AudioCaptureOptions options, const Clock* clock = nullptr);
    ~AudioCapture();  ///< stops
    AudioCapture(const AudioCapture&) = delete;
    AudioCapture& operator=(const AudioCapture&) = delete;

    /// Starts the device and the capture thread. Throws Error (device).
    void start();
    /// Stops capturing and joins the thread (samples stay readable).
    void stop();

    int rate() const { return options_.rate; }
    int channels() const { return options_.channels; }
    const AudioCaptureOptions& options() const { return options_; }
    /// Clock time of sample frame 0 (valid after start()).
    double start_time_s() const { return start_s_.load(); }
    /// Sample frames captured so far.
    std::int64_t frames() const;
    /// Interleaved samples of frames [from, to) (clamped to what was captured).
    std::vector<std::int16_t> samples(std::int64_t from, std::int64_t to) const;
    /// Clock time of sample frame `i` (from the stamp of its period; beyond the last one,
    /// extrapolated at the nominal rate).
    double time_of(std::int64_t i) const;
    /// First sample frame whose time is ≥ t_s (may be frames() when none is yet).
    std::int64_t frame_at(double t_s) const;
    /// Empty while capturing works; else why it stopped (one line naming the device).
    std::string error() const;
    AudioCaptureStats stats() const;

private:
    void run();
    struct Device;
    AudioCaptureOptions options_;
    SteadyClock own_clock_;
    const Clock* clock_;
    std::unique_ptr<Device> device_;
    std::atomic<bool> stop_{false};
    std::atomic<double> start_s_{0};
    std::thread thread_;
    mutable std::mutex mutex_;  // guards the fields below
    std::vector<std::int16_t> data_;
    std::vector<AudioStamp> stamps_;
    AudioCaptureStats stats_;
    std::string error_;
};

/// Samples of a capture (or any S16 source) as float audio.
Audio to_audio(const std::vector<std::int16_t>& samples, int rate, int channels);

}  // namespace mofrag::capture
