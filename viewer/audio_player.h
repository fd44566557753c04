#pragma once
#include "core/clock.h"
#include <cstdint>
#include <memory>
#include <string>

#include "core/take.h"

namespace mofrag::viewer {

/// How the audio of a take is played.
struct AudioOptions {
    std::string device = "default";  ///< ALSA PCM name ("default", "hw:0,0", "null", …)
    double latency_s = 0.1;          ///< audio queued ahead of the clock, s (0.02..1)
    bool valid(std::string* why) const;
};

/// Plays one Audio clip through ALSA on its own thread and keeps the playback clock that a
/// timeline follows. The clock runs in source seconds (0 = first sample) at `speed` while
/// playing; it keeps running past the end (silence is written) so that a longer take does
/// not stall, and finished() says when the clip is over. Play / pause / seek / speed change
/// flush the queued audio so that sound and clock agree again within a period. Where the
/// device reports how much it has queued (real sound cards), the clock is slewed towards
/// the sample actually being heard; a device that consumes without pacing (ALSA's "null")
/// is paced by the clock alone. All member functions are thread-safe and never block on the
/// device.
class AudioPlayer final : public PlaybackClock {
public:
    /// Opens `options.device` for `audio` (mono or interleaved multi-channel float samples,
    /// written as 16-bit PCM at audio.sample_rate). Starts paused at 0. Throws mofrag::Error
    /// with one line ("audio device 'X': …") if the device cannot be opened or configured,
    /// UsageError for bad options or an empty clip.
    AudioPlayer(Audio audio, const AudioOptions& options = {});
    ~AudioPlayer();
    AudioPlayer(const AudioPlayer&) = delete;
    AudioPlayer& operator=(const AudioPlayer&) = delete;

    /// Starts or stops the clock (and the sound) at the current position.
    void set_playing(bool playing) noexcept override;
    bool playing() const noexcept;
    /// Moves the clock to `t_s` source seconds (clamped to ≥ 0), keeping play / pause.
    void seek(double t_s) noexcept override;
    /// Clock rate relative to real time (0.05..16); the sound is resampled (pitch follows).
    void set_speed(double speed) noexcept override;
    /// Playback clock, source seconds: the sample being heard now.
    double position_s() const noexcept override;
    /// Length of the clip, s.
    double duration_s() const noexcept;
    /// True once the clock has passed the end of the clip.
    bool finished() const noexcept;
    /// Source seconds of the clip handed to the device so far (all plays and seeks summed).
    double written_s() const noexcept;
    /// Frames (at the clip's sample rate) written to the device so far, silence included.
    std::int64_t device_frames() const noexcept;
    /// Device errors recovered from (underruns, suspends) so far.
    std::int64_t recoveries() const noexcept;
    /// The ALSA device name in use.
    const std::string& device() const noexcept;

private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

}  // namespace mofrag::viewer
