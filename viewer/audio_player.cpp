#include "viewer/audio_player.h"

#include <alsa/asoundlib.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <mutex>
#include <thread>
#include <vector>

#include "core/error.h"

namespace mofrag::viewer {

bool AudioOptions::valid(std::string* why) const {
    auto fail = [&](const std::string& w) {
        if (why) *why = w;
        return false;
    };
    if (device.empty()) return fail("--audio-device must not be empty");
    if (!(latency_s >= 0.02 && latency_s <= 1.0)) return fail("audio latency must be in [0.02, 1] s");
    return true;
}

namespace {

using Clock = std::chrono::steady_clock;

// alsa-lib prints its own multi-line diagnostics to stderr (missing cards, unknown PCMs);
// the player reports one line of its own instead.
void quiet_alsa(const char*, int, const char*, int, const char*, ...) {}

}  // namespace

struct AudioPlayer::Impl {
    Audio audio;
    AudioOptions options;
    snd_pcm_t* pcm = nullptr;
    int channels = 1;
    int rate = 16000;
    std::int64_t frames = 0;  // clip length in sample frames
    snd_pcm_uframes_t period = 0, buffer = 0;

    // Clock state, guarded by `mutex` (held for a few instructions only).
    mutable std::mutex mutex;
    bool playing = false;
    double speed = 1;
    double anchor_s = 0;             // clock value at anchor_t
    Clock::time_point anchor_t = Clock::now();
    std::uint64_t generation = 0;    // bumped by every play / pause / seek / speed change
    std::condition_variable changed; // wakes the writer on a new generation or stop

    std::atomic<bool> stop{false};
    std::atomic<double> written_s{0};
    std::atomic<std::int64_t> device_frames{0}, recoveries{0};
    std::thread thread;
    std::vector<std::int16_t> pcm_buffer;

    double clock_locked(Clock::time_point now) const {
        if (!playing) return anchor_s;
        return anchor_s + std::chrono::duration<double>(now - anchor_t).count() * speed;
    }
    void reanchor_locked(Clock::time_point now) {
        anchor_s = clock_locked(now);
        anchor_t = now;
    }

    // Source sample of channel c at fractional frame position x (linear interpolation;
    // silence outside the clip).
    float sample(double x, int c) const {
        if (x < 0 || x >= static_cast<double>(frames)) return 0.f;
        const auto i = static_cast<std::int64_t>(x);
        const float f = static_cast<float>(x - static_cast<double>(i));
        const float a = audio.samples[static_cast<size_t>(i * channels + c)];
        const float b = i + 1 < frames ? audio.samples[static_cast<size_t>((i + 1) * channels + c)] : 0.f;
        return a + (b - a) * f;
    }

    // Sleeps up to `d`, returning early when the timeline changes or the player stops.
    void nap(std::chrono::microseconds d, std::uint64_t seen) {
        std::unique_lock lock(mutex);
        changed.wait_for(lock, d, [&] { return generation != seen || stop.load(); });
    }

    void restart_device() {
        snd_pcm_drop(pcm);
        snd_pcm_prepare(pcm);
    }

    void run() {
        std::uint64_t seen = ~std::uint64_t{0};
        double next = 0;  // source frame (fractional) of the next frame written
        const auto idle = std::chrono::microseconds(std::clamp<long>(
            static_cast<long>(0.5e6 * static_cast<double>(period) / rate), 500, 10000));
        while (!stop.load()) {
            const Clock::time_point now = Clock::now();
            std::uint64_t gen;
            bool play;
            double spd, clock_s;
            {
                std::lock_guard lock(mutex);
                gen = generation;
                play = playing;
                spd = speed;
                clock_s = clock_locked(now);
            }
            if (gen != seen) {  // the timeline moved: drop what is queued, start at the clock
                restart_device();
                next = clock_s * rate;
                seen = gen;
            }
            if (!play) {
                nap(std::chrono::milliseconds(50), seen);
                continue;
            }
            snd_pcm_sframes_t queued = 0;
            if (snd_pcm_delay(pcm, &queued) < 0) queued = 0;
            if (queued > 0) {
                // What is heard now is `queued` device frames behind the next write: slew the
                // clock towards it so that picture follows sound; resynchronise after a stall.
                const double heard_s = (next - static_cast<double>(queued) * spd) / rate;
                const double err = heard_s - clock_s;
                if (std::abs(err) > 0.25) {
                    restart_device();
                    next = clock_s * rate;
                    recoveries.fetch_add(1);
                } else if (std::abs(err) > 0.002) {
                    std::lock_guard lock(mutex);
                    if (generation == seen) anchor_s += 0.1 * err;
                }
            }
            const double want_end = (clock_s + options.latency_s * spd) * rate;
            auto wanted = static_cast<snd_pcm_sframes_t>((want_end - next) / spd);
            snd_pcm_sframes_t avail = snd_pcm_avail_update(pcm);
            if (avail < 0) {
                if (snd_pcm_recover(pcm, static_cast<int>(avail), 1) < 0) restart_device();
                recoveries.fetch_add(1);
                std::lock_guard lock(mutex);
                next = clock_locked(Clock::now()) * rate;
                continue;
            }
            const snd_pcm_sframes_t k =
                std::min({wanted, avail, static_cast<snd_pcm_sframes_t>(pcm_buffer.size() / channels)});
            if (k <= 0) {
                nap(idle, seen);
                continue;
            }
            double in_clip = 0;
            for (snd_pcm_sframes_t i = 0; i < k; ++i) {
                const double x = next + static_cast<double>(i) * spd;
                if (x >= 0 && x < static_cast<double>(frames)) in_clip += spd;
                for (int c = 0; c < channels; ++c) {
                    const float v = std::clamp(sample(x, c), -1.f, 1.f);
                    pcm_buffer[static_cast<size_t>(i * channels + c)] = static_cast<std::int16_t>(std::lrint(v * 32767.f));
                }
            }
            const snd_pcm_sframes_t r = snd_pcm_writei(pcm, pcm_buffer.data(), static_cast<snd_pcm_uframes_t>(k));
            if (r == -EAGAIN) {
                nap(idle, seen);
                continue;
            }
            if (r < 0) {
                if (snd_pcm_recover(pcm, static_cast<int>(r), 1) < 0) restart_device();
                recoveries.fetch_add(1);
                std::lock_guard lock(mutex);
                next = clock_locked(Clock::now()) * rate;
                continue;
            }
            next += static_cast<double>(r) * spd;
            device_frames.fetch_add(r);
            written_s.store(written_s.load() + in_clip * static_cast<double>(r) / static_cast<double>(k) / rate);
        }
        snd_pcm_drop(pcm);
    }
};

AudioPlayer::AudioPlayer(Audio audio, const AudioOptions& options) : impl_(std::make_unique<Impl>()) {
    std::string why;
    if (!options.valid(&why)) throw UsageError(why);
    if (audio.sample_rate <= 0 || audio.channels <= 0 || audio.samples.empty() ||
        audio.samples.size() % static_cast<size_t>(audio.channels) != 0)
        throw UsageError("audio clip is empty or its sample count does not match its channels");
    Impl& m = *impl_;
    m.options = options;
    m.channels = audio.channels;
    m.rate = audio.sample_rate;
    m.frames = static_cast<std::int64_t>(audio.samples.size() / static_cast<size_t>(audio.channels));
    m.audio = std::move(audio);

    snd_lib_error_set_handler(&quiet_alsa);
    const std::string where = "audio device '" + options.device + "': ";
    int e = snd_pcm_open(&m.pcm, options.device.c_str(), SND_PCM_STREAM_PLAYBACK, SND_PCM_NONBLOCK);
    if (e < 0) {
        m.pcm = nullptr;
        throw Error(where + "cannot open (" + snd_strerror(e) + ")");
    }
    auto fail = [&](const std::string& what, int err) {
        snd_pcm_close(m.pcm);
        m.pcm = nullptr;
        throw Error(where + what + " (" + snd_strerror(err) + ")");
    };
    e = snd_pcm_set_params(m.pcm, SND_PCM_FORMAT_S16, SND_PCM_ACCESS_RW_INTERLEAVED,
                           static_cast<unsigned>(m.channels), static_cast<unsigned>(m.rate), 1,
                           static_cast<unsigned>(options.latency_s * 1e6));
    if (e < 0)
        fail("cannot play " + std::to_string(m.channels) + " channel(s) of 16-bit PCM at " + std::to_string(m.rate) +
                 " Hz",
             e);
    e = snd_pcm_get_params(m.pcm, &m.buffer, &m.period);
    if (e < 0) fail("cannot read its buffer size", e);
    // Start as soon as one period is queued: the writer keeps only `latency` ahead of the
    // clock, which may be less than the start threshold snd_pcm_set_params chose.
    snd_pcm_sw_params_t* sw = nullptr;
    snd_pcm_sw_params_alloca(&sw);
    if (snd_pcm_sw_params_current(m.pcm, sw) == 0) {
        snd_pcm_sw_params_set_start_threshold(m.pcm, sw, std::max<snd_pcm_uframes_t>(1, m.period));
        snd_pcm_sw_params(m.pcm, sw);
    }
    m.pcm_buffer.assign(static_cast<size_t>(std::max<snd_pcm_uframes_t>(m.period, 64)) * m.channels, 0);
    m.thread = std::thread([&m] { m.run(); });
}

AudioPlayer::~AudioPlayer() {
    {
        std::lock_guard lock(impl_->mutex);
        impl_->stop = true;
    }
    impl_->changed.notify_all();
    if (impl_->thread.joinable()) impl_->thread.join();
    if (impl_->pcm) snd_pcm_close(impl_->pcm);
}

void AudioPlayer::set_playing(bool playing) noexcept {
    std::lock_guard lock(impl_->mutex);
    if (impl_->playing == playing) return;
    impl_->reanchor_locked(Clock::now());
    impl_->playing = playing;
    ++impl_->generation;
    impl_->changed.notify_all();
}

bool AudioPlayer::playing() const noexcept {
    std::lock_guard lock(impl_->mutex);
    return impl_->playing;
}

void AudioPlayer::seek(double t_s) noexcept {
    std::lock_guard lock(impl_->mutex);
    impl_->anchor_s = std::isfinite(t_s) ? std::max(0.0, t_s) : 0.0;
    impl_->anchor_t = Clock::now();
    ++impl_->generation;
    impl_->changed.notify_all();
}

void AudioPlayer::set_speed(double speed) noexcept {
    if (!std::isfinite(speed)) return;
    speed = std::clamp(speed, 0.05, 16.0);
    std::lock_guard lock(impl_->mutex);
    if (impl_->speed == speed) return;
    impl_->reanchor_locked(Clock::now());
    impl_->speed = speed;
    ++impl_->generation;
    impl_->changed.notify_all();
}

double AudioPlayer::position_s() const noexcept {
    std::lock_guard lock(impl_->mutex);
    return impl_->clock_locked(Clock::now());
}

double AudioPlayer::duration_s() const noexcept { return static_cast<double>(impl_->frames) / impl_->rate; }

bool AudioPlayer::finished() const noexcept { return position_s() >= duration_s(); }

double AudioPlayer::written_s() const noexcept { return impl_->written_s.load(); }

std::int64_t AudioPlayer::device_frames() const noexcept { return impl_->device_frames.load(); }

std::int64_t AudioPlayer::recoveries() const noexcept { return impl_->recoveries.load(); }

const std::string& AudioPlayer::device() const noexcept { return impl_->options.device; }

}  // namespace mofrag::viewer
