#include "capture/audio_capture.h"

#include <alsa/asoundlib.h>

#include <algorithm>
#include <chrono>
#include <cmath>

#include "core/error.h"

namespace mofrag::capture {

bool AudioCaptureOptions::valid(std::string* why) const {
    auto fail = [&](const std::string& w) {
        if (why) *why = w;
        return false;
    };
    if (device.empty()) return fail("--audio-device must not be empty");
    if (rate < 4000 || rate > 192000) return fail("audio rate must be in [4000, 192000] Hz");
    if (channels < 1 || channels > 8) return fail("audio channels must be in [1, 8]");
    if (!(period_s >= 0.001 && period_s <= 0.1)) return fail("audio period must be in [0.001, 0.1] s");
    if (!(buffer_s >= 2 * period_s && buffer_s <= 5)) return fail("audio buffer must be in [2 periods, 5 s]");
    return true;
}

namespace {

// alsa-lib prints its own multi-line diagnostics to stderr; the capture reports one line.
void quiet_alsa(const char*, int, const char*, int, const char*, ...) {}

}  // namespace

struct AudioCapture::Device {
    snd_pcm_t* pcm = nullptr;
    snd_pcm_uframes_t period = 0, buffer = 0;
    ~Device() {
        if (pcm) snd_pcm_close(pcm);
    }
};

AudioCapture::AudioCapture(AudioCaptureOptions options, const Clock* clock)
    : options_(std::move(options)), clock_(clock ? clock : &own_clock_), device_(std::make_unique<Device>()) {
    std::string why;
    if (!options_.valid(&why)) throw UsageError(why);
    snd_lib_error_set_handler(&quiet_alsa);
    const std::string where = "audio device '" + options_.device + "': ";
    int e = snd_pcm_open(&device_->pcm, options_.device.c_str(), SND_PCM_STREAM_CAPTURE, SND_PCM_NONBLOCK);
    if (e < 0) {
        device_->pcm = nullptr;
        throw Error(where + "cannot open for capture (" + snd_strerror(e) + ")");
    }
    e = snd_pcm_set_params(device_->pcm, SND_PCM_FORMAT_S16, SND_PCM_ACCESS_RW_INTERLEAVED,
                           static_cast<unsigned>(options_.channels), static_cast<unsigned>(options_.rate), 0,
                           static_cast<unsigned>(options_.buffer_s * 1e6));
    if (e < 0)
        throw Error(where + "cannot capture " + std::to_string(options_.channels) + " channel(s) of 16-bit PCM at " +
                    std::to_string(options_.rate) + " Hz (" + snd_strerror(e) + ")");
    e = snd_pcm_get_params(device_->pcm, &device_->buffer, &device_->period);
    if (e < 0) throw Error(where + "cannot read its buffer size (" + snd_strerror(e) + ")");
}

AudioCapture::~AudioCapture() { stop(); }

void AudioCapture::start() {
    if (thread_.joinable()) return;
    const std::string where = "audio device '" + options_.device + "': ";
    int e = snd_pcm_prepare(device_->pcm);
    if (e >= 0) e = snd_pcm_start(device_->pcm);
    if (e < 0) throw Error(where + "cannot start capturing (" + snd_strerror(e) + ")");
    start_s_.store(clock_->now_s());
    stop_.store(false);
    thread_ = std::thread([this] { run(); });
}

void AudioCapture::stop() {
    stop_.store(true);
    if (thread_.joinable()) thread_.join();
    if (device_->pcm) snd_pcm_drop(device_->pcm);
}

void AudioCapture::run() {
    snd_pcm_t* pcm = device_->pcm;
    const int ch = options_.channels;
    const double rate = options_.rate;
    const auto chunk = static_cast<snd_pcm_uframes_t>(std::max(16.0, std::round(options_.period_s * rate)));
    std::vector<std::int16_t> buf(chunk * static_cast<size_t>(ch));
    const double t0 = start_s_.load();
    std::int64_t next = 0;  // sample frame index of the next read
    auto fail = [&](const std::string& what, int err) {
        std::lock_guard lock(mutex_);
        error_ = "audio device '" + options_.device + "': " + what + " (" + snd_strerror(err) + ")";
    };
    while (!stop_.load()) {
        // Never hand out samples before they are due: a real device is never ahead, a
        // file-backed one would deliver its whole file at once.
        const double due = t0 + static_cast<double>(next + static_cast<std::int64_t>(chunk)) / rate;
        const double now = clock_->now_s();
        if (now < due) {
            std::this_thread::sleep_for(std::chrono::duration<double>(std::min(due - now, 0.005)));
            continue;
        }
        const snd_pcm_sframes_t r = snd_pcm_readi(pcm, buf.data(), chunk);
        if (r == -EAGAIN) {
            snd_pcm_wait(pcm, 20);
            continue;
        }
        if (r < 0) {
            if (r == -EPIPE || r == -ESTRPIPE) {
                // Overrun: samples were lost while the device was full. Keep the timeline
                // by the clock (the gap is filled with silence).
                if (snd_pcm_recover(pcm, static_cast<int>(r), 1) < 0 || snd_pcm_start(pcm) < 0) {
                    fail("capture stopped after an overrun", static_cast<int>(r));
                    return;
                }
                const auto lost = static_cast<std::int64_t>((clock_->now_s() - t0) * rate) - next;
                std::lock_guard lock(mutex_);
                ++stats_.overruns;
                if (lost > 0) {
                    stamps_.push_back({next, t0 + static_cast<double>(next) / rate});
                    data_.resize(data_.size() + static_cast<size_t>(lost * ch), 0);
                    stats_.lost_frames += lost;
                    stats_.frames += lost;
                    next += lost;
                }
                continue;
            }
            fail("capture failed", static_cast<int>(r));
            return;
        }
        if (r == 0) {
            snd_pcm_wait(pcm, 20);
            continue;
        }
        const double after = clock_->now_s();
        snd_pcm_sframes_t queued = snd_pcm_avail_update(pcm);
        if (queued < 0 || static_cast<snd_pcm_uframes_t>(queued) > device_->buffer) queued = 0;
        const double measured = after - static_cast<double>(r + queued) / rate;
        const double model = t0 + static_cast<double>(next) / rate;
        std::lock_guard lock(mutex_);
        if (measured < model - 0.5 / rate) stats_.paced = true;
        stamps_.push_back({next, std::max(measured, model)});
        data_.insert(data_.end(), buf.begin(), buf.begin() + r * ch);
        stats_.frames += r;
        ++stats_.periods;
        next += r;
    }
}

std::int64_t AudioCapture::frames() const {
    std::lock_guard lock(mutex_);
    return stats_.frames;
}

std::vector<std::int16_t> AudioCapture::samples(std::int64_t from, std::int64_t to) const {
    std::lock_guard lock(mutex_);
    from = std::clamp<std::int64_t>(from, 0, stats_.frames);
    to = std::clamp<std::int64_t>(to, from, stats_.frames);
    const auto ch = static_cast<std::int64_t>(options_.channels);
    return {data_.begin() + from * ch, data_.begin() + to * ch};
}

double AudioCapture::time_of(std::int64_t i) const {
    std::lock_guard lock(mutex_);
    const double rate = options_.rate;
    auto it = std::upper_bound(stamps_.begin(), stamps_.end(), i,
                               [](std::int64_t v, const AudioStamp& s) { return v < s.first; });
    if (it == stamps_.begin()) return start_s_.load() + static_cast<double>(i) / rate;
    --it;
    return it->time_s + static_cast<double>(i - it->first) / rate;
}

std::int64_t AudioCapture::frame_at(double t_s) const {
    std::lock_guard lock(mutex_);
    const double rate = options_.rate;
    if (stamps_.empty()) return 0;
    auto it = std::upper_bound(stamps_.begin(), stamps_.end(), t_s,
                               [](double v, const AudioStamp& s) { return v < s.time_s; });
    if (it == stamps_.begin()) return 0;
    const AudioStamp& s = *(it - 1);
    const std::int64_t end = it == stamps_.end() ? stats_.frames : it->first;
    const auto i = s.first + static_cast<std::int64_t>(std::ceil((t_s - s.time_s) * rate - 1e-9));
    return std::clamp(i, s.first, end);
}

std::string AudioCapture::error() const {
    std::lock_guard lock(mutex_);
    return error_;
}

AudioCaptureStats AudioCapture::stats() const {
    std::lock_guard lock(mutex_);
    return stats_;
}

Audio to_audio(const std::vector<std::int16_t>& samples, int rate, int channels) {
    Audio a;
    a.sample_rate = rate;
    a.channels = channels;
    a.samples.resize(samples.size());
    for (size_t i = 0; i < samples.size(); ++i) a.samples[i] = static_cast<float>(samples[i]) / 32768.f;
    return a;
}

}  // namespace mofrag::capture
