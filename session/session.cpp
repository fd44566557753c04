#include "session/session.h"

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstring>
#include <deque>
#include <fstream>
#include <iostream>
#include <mutex>
#include <nlohmann/json.hpp>
#include <thread>

#include "align/label.h"
#include "capture/audio_capture.h"
#include "capture/feed_record.h"
#include "capture/first_frame_time.h"
#include "capture/recorder.h"
#include "capture/vicon_client.h"
#include "core/clock.h"
#include "core/error.h"
#include "core/take.h"
#include "hardware/hid.h"
#include "hardware/trigger.h"
#include "hardware/reference_video.h"
#include "live/engine.h"
#include "live/faces.h"
#include "live/sinks.h"
#include "live/stats.h"
#include "live/sources.h"
#include "replay/c3d.h"
#include "replay/file_write.h"
#include "replay/json_file.h"
#include "replay/output_lock.h"
#include "replay/text_lines.h"
#include "replay/wav.h"
#include "synth/corpus_build.h"
#include "tts/text.h"

namespace mofrag::session {

namespace fs = std::filesystem;
using nlohmann::json;

void PanelCommands::push(std::string command) {
    std::lock_guard lock(mutex_);
    queue_.push_back(std::move(command));
}

std::vector<std::string> PanelCommands::take() {
    std::lock_guard lock(mutex_);
    std::vector<std::string> out;
    out.swap(queue_);
    return out;
}

bool SessionOptions::valid(std::string* why) const {
    auto fail = [&](const std::string& w) {
        if (why) *why = w;
        return false;
    };
    if (host.empty()) return fail("--feed needs a host");
    if (port <= 0 || port > 65535) return fail("--feed port must be in [1, 65535]");
    if (corpus.empty()) return fail("--corpus is required");
    if (prompts.empty()) return fail("--prompts is required");
    if (!audio_in && audio_device.empty()) return fail("--audio-device must not be empty");
    if (audio_rate < 4000 || audio_rate > 192000) return fail("--audio-rate must be in [4000, 192000] Hz");
    if (!(feed_timeout_s > 0)) return fail("feed timeout must be > 0");
    if (!(stall_s > 0)) return fail("stall time must be > 0");
    if (!(pre_roll_s >= 0 && pre_roll_s <= 10)) return fail("--pre-roll must be in [0, 10] s");
    if (!(vad_start_s > 0 && vad_stop_s > 0)) return fail("voice activity times must be > 0");
    if (monitor && !(monitor_hz > 0)) return fail("monitor rate must be > 0");
    if (label && !labelling.valid(why)) return false;
    return true;
}

std::vector<std::string> read_prompts(const fs::path& path) {
    // UTF-8 lines (a BOM skipped), each error naming the file and line; a prompt is bounded
    // as everywhere else (tts::kMaxPromptChars).
    std::vector<std::string> out;
    for (const replay::TextLine& l : replay::read_text_lines(path, "prompts", tts::kMaxPromptChars)) {
        const std::string& line = l.text;
        const auto b = line.find_first_not_of(" \t");
        if (b == std::string::npos || line[b] == '#') continue;
        const auto e = line.find_last_not_of(" \t");
        out.push_back(line.substr(b, e - b + 1));
    }
    if (out.empty()) throw Error(path.string() + ": no prompts (one a line; blank lines and # comments are skipped)");
    return out;
}

namespace {

// Where the take's sound comes from: a capture device, or a WAV paired with the feed.
class AudioIn {
public:
    virtual ~AudioIn() = default;
    virtual int rate() const = 0;
    virtual int channels() const = 0;
    virtual std::int64_t frames() const = 0;
    virtual double time_of(std::int64_t i) const = 0;
    virtual std::int64_t frame_at(double t) const = 0;
    virtual std::vector<std::int16_t> samples(std::int64_t a, std::int64_t b) const = 0;
    virtual std::string error() const = 0;
    /// The feed's first frame arrived at clock time t (a WAV starts there).
    virtual void feed_started(double t) { (void)t; }
};

class DeviceIn final : public AudioIn {
public:
    DeviceIn(const std::string& device, int rate, const Clock* clock) {
        capture::AudioCaptureOptions o;
        o.device = device;
        o.rate = rate;
        cap_ = std::make_unique<capture::AudioCapture>(o, clock);
    }
    void feed_started(double) override { cap_->start(); }
    int rate() const override { return cap_->rate(); }
    int channels() const override { return cap_->channels(); }
    std::int64_t frames() const override { return cap_->frames(); }
    double time_of(std::int64_t i) const override { return cap_->time_of(i); }
    std::int64_t frame_at(double t) const override { return cap_->frame_at(t); }
    std::vector<std::int16_t> samples(std::int64_t a, std::int64_t b) const override { return cap_->samples(a, b); }
    std::string error() const override { return cap_->error(); }

private:
    std::unique_ptr<capture::AudioCapture> cap_;
};

class WavIn final : public AudioIn {
public:
    WavIn(const fs::path& path, const Clock* clock) : clock_(clock) {
        const Audio a = replay::read_wav(path);
        // A bad file, not a bad command line: exit 1 like every other file that cannot be used.
        if (a.samples.empty()) throw FormatError(path, "the recording is empty (no samples)");
        rate_ = a.sample_rate;
        channels_ = a.channels;
        data_.resize(a.samples.size());
        for (size_t i = 0; i < data_.size(); ++i)
            data_[i] = static_cast<std::int16_t>(std::clamp(std::lrint(a.samples[i] * 32768.0), -32768L, 32767L));
    }
    int rate() const override { return rate_; }
    int channels() const override { return channels_; }
    std::int64_t total() const { return static_cast<std::int64_t>(data_.size()) / channels_; }
    std::int64_t frames() const override {
        if (!started_) return 0;
        const auto n = static_cast<std::int64_t>((clock_->now_s() - t0_) * rate_);
        return std::clamp<std::int64_t>(n, 0, total());
    }
    double time_of(std::int64_t i) const override { return t0_ + static_cast<double>(i) / rate_; }
    std::int64_t frame_at(double t) const override {
        return std::max<std::int64_t>(0, static_cast<std::int64_t>(std::ceil((t - t0_) * rate_ - 1e-9)));
    }
    std::vector<std::int16_t> samples(std::int64_t a, std::int64_t b) const override {
        a = std::clamp<std::int64_t>(a, 0, total());
        b = std::clamp<std::int64_t>(b, a, total());
        return {data_.begin() + a * channels_, data_.begin() + b * channels_};
    }
    std::string error() const override { return ""; }
    void feed_started(double t) override {
        t0_ = t;
        started_ = true;
    }

private:
    const Clock* clock_;
    int rate_ = 0, channels_ = 1;
    std::vector<std::int16_t> data_;
    std::atomic<bool> started_{false};
    double t0_ = 0;
};

// What the take sink recorded, as told by TakeSink::stop().
struct SinkTake {
    std::int64_t appended = 0;        // frames handed to the recorder (pre-roll included)
    capture::RecorderStats file;      // what went into NAME.c3d
    double first_receive_s = 0;       // receive time of the take's first frame
    std::string error;                // why writing the take failed ("" if it did not)
};

// The engine's sink that records the take: its frames go to NAME.c3d as they arrive, through
// the same crash-safe recorder `record` uses (gaps occluded, a restarted feed a new segment
// after its outage), so a killed session leaves the take on disk up to its last flush.
class TakeSink final : public live::Sink {
public:
    TakeSink(double rate, const MarkerLayout& layout) : rate_(rate > 0 ? rate : 120), layout_(layout) {}
    void frame(const live::EngineFrame& f) noexcept override {
        std::lock_guard lock(mutex_);
        const MarkerFrame& raw = f.pipeline->raw;
        last_receive_s_ = raw.receive_time_s;
        ++received_total_;
        const bool restart = restart_pending_;
        restart_pending_ = false;
        try {
            if (!recording_) {
                // The pre-roll: the newest frames since the previous take, kept for the next.
                // It never reaches back across a restarted feed's outage.
                if (restart) pre_.clear();
                if (keep_ > 0) {
                    pre_.push_back(f.pipeline->raw);
                    while (static_cast<std::int64_t>(pre_.size()) > keep_) pre_.pop_front();
                }
                return;
            }
            if (restart) restarted_ = true;
            append(raw, restart);
        } catch (const std::exception& e) {
            if (error_.empty()) error_ = e.what();
        } catch (...) {
            if (error_.empty()) error_ = "out of memory";
        }
    }
    /// The next frame is the first of a restarted feed (its numbering started again).
    void note_restart() {
        std::lock_guard lock(mutex_);
        restart_pending_ = true;
    }
    /// Frames kept while no take records: the newest `keep_s` seconds' worth.
    void set_pre_roll(double keep_s) {
        std::lock_guard lock(mutex_);
        keep_ = keep_s > 0 ? static_cast<std::int64_t>(std::ceil(keep_s * rate_)) + 2 : 0;
    }
    /// Starts a take written to `c3d` with the kept frames dated at or after clock time `from_s`.
    void start(const fs::path& c3d, double from_s) {
        std::lock_guard lock(mutex_);
        first_frame_time_.reset();
        appended_ = 0;
        first_receive_s_.reset();
        error_.clear();
        restarted_ = false;
        recorder_.reset();
        try {
            recorder_ = std::make_unique<capture::Recorder>(c3d);
            // The kept frames are dated as the take's are: by the least delayed of them.
            double origin = 0;
            for (size_t k = 0; k < pre_.size(); ++k) {
                const double o = pre_[k].receive_time_s - static_cast<double>(pre_[k].index) / rate_;
                origin = k == 0 ? o : std::min(origin, o);
            }
            for (const auto& f : pre_)
                if (origin + static_cast<double>(f.index) / rate_ >= from_s - 0.25 / rate_) append(f, false);
        } catch (const std::exception& e) {
            error_ = e.what();
        }
        pre_.clear();
        recording_ = true;
    }
    /// Stops the take and closes its file.
    SinkTake stop() {
        std::lock_guard lock(mutex_);
        recording_ = false;
        pre_.clear();  // a pre-roll never reaches back into this take
        SinkTake t;
        if (recorder_) {
            try {
                recorder_->close();
            } catch (const std::exception& e) {
                if (error_.empty()) error_ = e.what();
            }
            t.file = recorder_->stats();
        }
        recorder_.reset();
        t.appended = appended_;
        t.first_receive_s = first_receive_s_.value_or(0);
        t.error = error_;
        return t;
    }
    std::int64_t recorded() const {
        std::lock_guard lock(mutex_);
        return appended_;
    }
    double last_receive_s() const {
        std::lock_guard lock(mutex_);
        return last_receive_s_;
    }
    /// Receive time of the take's first frame; std::nullopt before it.
    std::optional<double> first_receive_s() const {
        std::lock_guard lock(mutex_);
        return first_receive_s_;
    }
    /// Clock time of the take's first frame (capture::FirstFrameTime), or of `fallback`'s
    /// receive when none was estimated.
    double first_frame_time_s(double fallback) const {
        std::lock_guard lock(mutex_);
        return first_frame_time_.time_s().value_or(fallback);
    }
    std::int64_t received_total() const {
        std::lock_guard lock(mutex_);
        return received_total_;
    }

private:
    // Under mutex_, while recording. Throws what the recorder throws.
    void append(const MarkerFrame& f, bool restart) {
        if (!recorder_ || !error_.empty()) return;
        if (!first_receive_s_) first_receive_s_ = f.receive_time_s;
        // The take's first frame on the clock (a renumbered feed's frames do not count).
        if (!restarted_) first_frame_time_.add(f.index, f.receive_time_s, rate_);
        recorder_->append(f, layout_, rate_, restart);
        recorder_->tick(f.receive_time_s);
        ++appended_;
    }

    mutable std::mutex mutex_;
    bool recording_ = false, restart_pending_ = false, restarted_ = false;
    std::unique_ptr<capture::Recorder> recorder_;
    std::deque<MarkerFrame> pre_;
    std::int64_t keep_ = 0;
    double rate_;
    MarkerLayout layout_;
    double last_receive_s_ = 0;
    std::optional<double> first_receive_s_;
    capture::FirstFrameTime first_frame_time_;
    std::int64_t appended_ = 0;
    std::int64_t received_total_ = 0;
    std::string error_;
};

// The feed on its own thread: client → engine → take sink.
class Feed {
public:
    Feed(const SessionOptions& o, const Clock* clock) : host_(o.host), port_(o.port) {
        client_ = live::open_feed(o.host, o.port, clock, nullptr, [](const std::string&) {});
        clock_ = clock;
    }
    ~Feed() { stop(); }
    // Waits for the first frame and builds the engine (with the monitor's face and view sink
    // when there is a monitor); false on timeout. `first_frame` is called with its receive
    // time as soon as it arrives; `decorate` fills in the monitor's states.
    bool start(const SessionOptions& o, const std::function<void(double)>& first_frame,
               const std::function<void(ViewState&)>& decorate) {
        const double timeout_s = o.feed_timeout_s;
        const double until = clock_->now_s() + timeout_s;
        std::optional<MarkerFrame> first;
        while (!first && clock_->now_s() < until) {
            if (!client_->wait_ready(0.1)) continue;
            first = client_->next();
        }
        if (!first) return false;
        first_receive_s_ = first->receive_time_s;
        first_frame(first_receive_s_);
        layout_ = client_->layout();
        rate_ = client_->rate_hz();
        if (o.monitor) {
            engine_ = live::make_engine(layout_, rate_, o.engine, o.face, clock_, &face_note_);
        } else {
            engine_ = std::make_unique<live::Engine>(layout_, rate_, o.engine, nullptr, clock_);
        }
        sink_ = std::make_unique<TakeSink>(rate_, layout_);
        // A voice start comes vad_start_s (and a window, a poll) after the onset it dates.
        sink_->set_pre_roll(o.pre_roll_s > 0 ? o.pre_roll_s + (o.vad ? o.vad_start_s : 0) + 0.25 : 0);
        engine_->add_sink(sink_.get());
        if (o.monitor) {
            view_ = std::make_unique<live::ViewSink>(o.monitor, o.monitor_hz, decorate);
            engine_->add_sink(view_.get());
            view_->begin(*engine_);
        }
        thread_ = std::thread([this, f = std::move(*first)]() mutable {
            engine_->process(f);
            while (!stop_.load()) {
                auto next = client_->next();
                if (!next) {
                    if (client_->finished()) break;
                    continue;
                }
                // A restarted server continues the take as a new segment (as `record` does).
                if (client_->restarted()) sink_->note_restart();
                if (next->size() != layout_.size()) continue;  // a changed layout is not recorded
                engine_->process(*next);
            }
        });
        return true;
    }
    void stop() {
        stop_.store(true);
        if (thread_.joinable()) thread_.join();
        if (client_) client_->stop();
    }
    TakeSink& sink() { return *sink_; }
    const MarkerLayout& layout() const { return layout_; }
    double rate() const { return rate_; }
    double first_receive_s() const { return first_receive_s_; }
    std::uint64_t disconnects() const { return client_->stats().disconnects; }
    capture::ClientStats stats() const { return client_->stats(); }
    /// Why the monitor shows markers only ("" when it shows the face).
    const std::string& face_note() const { return face_note_; }
    bool connected() const { return client_->connected(); }
    std::string address() const { return host_ + ":" + std::to_string(port_); }

private:
    std::string host_;
    int port_;
    const Clock* clock_ = nullptr;
    std::unique_ptr<capture::ViconClient> client_;
    std::unique_ptr<live::Engine> engine_;
    std::unique_ptr<TakeSink> sink_;
    std::unique_ptr<live::ViewSink> view_;
    std::string face_note_;
    MarkerLayout layout_;
    double rate_ = 0;
    double first_receive_s_ = 0;
    std::atomic<bool> stop_{false};
    std::thread thread_;
};

// Lines from the command stream on a thread of their own (so voice activity and the feed
// are watched while waiting for a key).
class Commands {
public:
    explicit Commands(std::istream& in) : shared_(std::make_shared<Shared>()) {
        // The reader owns its share of the queue: a terminal read cannot be interrupted, so
        // the thread is detached and may outlive the session (it ends with the input).
        std::thread([sh = shared_, &in] {
            std::string line;
            while (std::getline(in, line)) {
                if (!line.empty() && line.back() == '\r') line.pop_back();
                std::lock_guard lock(sh->mutex);
                if (sh->closed) return;
                sh->lines.push_back(line);
                sh->cv.notify_all();
            }
            std::lock_guard lock(sh->mutex);
            sh->eof = true;
            sh->cv.notify_all();
        }).detach();
    }
    ~Commands() {
        std::lock_guard lock(shared_->mutex);
        shared_->closed = true;
    }
    Commands(const Commands&) = delete;
    Commands& operator=(const Commands&) = delete;
    /// The next command within timeout_s; nullopt on timeout; at the end of input "q" if
    /// `eof_quits`, else nothing more.
    std::optional<std::string> next(double timeout_s, bool eof_quits) {
        Shared& sh = *shared_;
        std::unique_lock lock(sh.mutex);
        sh.cv.wait_for(lock, std::chrono::duration<double>(timeout_s),
                       [&] { return !sh.lines.empty() || (sh.eof && eof_quits); });
        if (!sh.lines.empty()) {
            std::string l = sh.lines.front();
            sh.lines.pop_front();
            const auto b = l.find_first_not_of(" \t");
            return b == std::string::npos ? std::string() : l.substr(b, l.find_last_not_of(" \t") - b + 1);
        }
        if (sh.eof && eof_quits) return std::string("q");
        return std::nullopt;
    }

private:
    struct Shared {
        std::mutex mutex;
        std::condition_variable cv;
        std::deque<std::string> lines;
        bool eof = false, closed = false;
    };
    std::shared_ptr<Shared> shared_;
};

struct PromptState {
    std::string text;
    std::string status = "pending";  // pending, recorded, skipped
    std::vector<std::string> takes;  // every take of this prompt, oldest first
    std::string accepted;            // the take accepted into the corpus, if any
};

struct State {
    std::vector<PromptState> prompts;
    int current = 0;
};

json state_json(const State& s, const fs::path& prompts_file) {
    json j;
    j["version"] = 1;
    j["prompts_file"] = replay::json_path(prompts_file);
    j["current"] = s.current;
    j["prompts"] = json::array();
    for (const auto& p : s.prompts)
        j["prompts"].push_back({{"text", p.text}, {"status", p.status}, {"takes", p.takes}, {"accepted", p.accepted}});
    return j;
}

// The saved state for these prompts (matched by text; new prompts are pending).
State load_state(const fs::path& file, const std::vector<std::string>& prompts, bool* resumed) {
    State s;
    for (const auto& p : prompts) s.prompts.push_back({p, "pending", {}, ""});
    *resumed = false;
    if (!fs::exists(file)) return s;
    const json j = replay::read_json_file(file);
    if (!j.is_object() || !j.contains("prompts") || !j["prompts"].is_array())
        throw FormatError(file, "not a session state file (no prompts array)");
    std::vector<bool> used(s.prompts.size(), false);
    for (const auto& e : j["prompts"]) {
        const std::string text = e.value("text", "");
        for (size_t i = 0; i < s.prompts.size(); ++i) {
            if (used[i] || s.prompts[i].text != text) continue;
            used[i] = true;
            s.prompts[i].status = e.value("status", "pending");
            s.prompts[i].takes = e.value("takes", std::vector<std::string>{});
            s.prompts[i].accepted = e.value("accepted", "");
            break;
        }
    }
    *resumed = true;
    return s;
}

int first_pending(const State& s, int from) {
    const int n = static_cast<int>(s.prompts.size());
    for (int k = 0; k < n; ++k) {
        const int i = (from + k) % n;
        if (s.prompts[static_cast<size_t>(i)].status == "pending") return i;
    }
    return -1;
}

std::string take_name(const fs::path& dir, int prompt) {
    char stem[32];
    for (int t = 1;; ++t) {
        std::snprintf(stem, sizeof stem, "p%03d_t%d", prompt + 1, t);
        const std::string s = stem;
        if (!fs::exists(dir / (s + ".c3d")) && !fs::exists(dir / (s + ".wav")) && !fs::exists(dir / (s + ".take.json")))
            return s;
    }
}

json take_json(const TakeRecord& t, double rate, const std::string& feed, const std::string& audio_source) {
    json j = {{"version", 1},
              {"name", t.name},
              {"prompt", t.prompt},
              {"text", t.text},
              {"feed", feed},
              {"rate_hz", rate},
              {"frames", t.frames},
              {"received", t.received},
              {"audio", audio_source},
              {"audio_rate", t.audio_rate},
              {"audio_samples", t.audio_samples},
              {"analog_rate", t.analog_rate},
              {"audio_offset_s", t.audio_offset_s},
              {"motion_start_s", t.motion_start_s},
              {"pre_roll_s", t.pre_roll_s},
              {"feed_dropped", t.feed_dropped},
              {"feed_ended", t.feed_ended},
              {"marks_s", t.marks_s},
              {"retaken", false}};
    if (!t.audio_error.empty()) j["audio_error"] = t.audio_error;
    j["audio_short"] = t.audio_short;
    j["audio_expected"] = t.audio_expected;
    if (!t.video.empty() || !t.video_error.empty())
        j["video"] = {{"file", t.video.filename().string()}, {"table", t.video_table.filename().string()},
                      {"frames", t.video_frames}, {"dropped", t.video_dropped}, {"error", t.video_error}};
    return j;
}

// Marks an earlier take's sidecar as retaken (the take's own files are left as they are).
void mark_retaken(const fs::path& dir, const std::string& name, const std::string& by) {
    const fs::path p = dir / (name + ".take.json");
    if (!fs::exists(p)) return;
    json j = replay::read_json_file(p);
    j["retaken"] = true;
    j["retaken_by"] = by;
    replay::replace_file_bytes(p, j.dump(2) + "\n");
}

// Voice activity on the audio: RMS over 20 ms windows against a threshold.
class Vad {
public:
    Vad(const SessionOptions& o, const AudioIn& audio) : o_(o), audio_(audio) {
        win_ = std::max(1, audio.rate() / 50);
        threshold_ = 32768.0 * std::pow(10.0, o.vad_threshold_db / 20.0);
    }
    void reset_to(std::int64_t i) {
        pos_ = i;
        run_ = 0;
        onset_ = -1;
    }
    /// Scans new audio; returns the sample frame where `voiced` (true: voice, false:
    /// silence) began and lasted long enough, or -1.
    std::int64_t scan(bool voiced) {
        const std::int64_t avail = audio_.frames();
        const std::int64_t need = static_cast<std::int64_t>((voiced ? o_.vad_start_s : o_.vad_stop_s) * audio_.rate());
        while (pos_ + win_ <= avail) {
            const auto s = audio_.samples(pos_, pos_ + win_);
            double e = 0;
            for (auto v : s) e += static_cast<double>(v) * v;
            const bool is_voice = std::sqrt(e / static_cast<double>(std::max<size_t>(s.size(), 1))) >= threshold_;
            if (is_voice == voiced) {
                if (onset_ < 0) onset_ = pos_;
                run_ += win_;
            } else {
                onset_ = -1;
                run_ = 0;
            }
            pos_ += win_;
            if (onset_ >= 0 && run_ >= need) return onset_;
        }
        return -1;
    }

private:
    const SessionOptions& o_;
    const AudioIn& audio_;
    int win_ = 320;
    double threshold_ = 0;
    std::int64_t pos_ = 0, run_ = 0, onset_ = -1;
};

// Labels the takes on a thread of its own, in the order they were written, so the next take
// can start while the last one is aligned (a second or more).
class Labeller {
public:
    using Line = std::function<void(const std::string&)>;
    Labeller(const align::LabelOptions& options, Line ui, Line warn)
        : options_(options), ui_(std::move(ui)), warn_(std::move(warn)), thread_([this] { work(); }) {}
    ~Labeller() { finish(); }
    Labeller(const Labeller&) = delete;
    Labeller& operator=(const Labeller&) = delete;
    void add(const TakeRecord& t) {
        std::lock_guard lock(mutex_);
        queue_.push_back(t);
        cv_.notify_all();
    }
    /// Waits until take `name` is labelled (or could not be); false if it was never queued.
    bool wait(const std::string& name) {
        std::unique_lock lock(mutex_);
        const auto queued = [&] {
            if (busy_ == name) return true;
            return std::any_of(queue_.begin(), queue_.end(), [&](const TakeRecord& t) { return t.name == name; });
        };
        if (!queued() && std::find(done_.begin(), done_.end(), name) == done_.end()) return false;
        cv_.wait(lock, [&] { return !queued(); });
        return true;
    }
    /// Labels what is queued, then stops the thread.
    void finish() {
        {
            std::lock_guard lock(mutex_);
            stop_ = true;
            cv_.notify_all();
        }
        if (thread_.joinable()) thread_.join();
    }
    int labelled() const {
        std::lock_guard lock(mutex_);
        return labelled_;
    }
    int flagged() const {
        std::lock_guard lock(mutex_);
        return flagged_;
    }

private:
    void work() {
        std::unique_lock lock(mutex_);
        for (;;) {
            cv_.wait(lock, [&] { return stop_ || !queue_.empty(); });
            if (queue_.empty()) return;
            const TakeRecord t = queue_.front();
            queue_.pop_front();
            busy_ = t.name;
            lock.unlock();
            const int result = label(t);
            lock.lock();
            busy_.clear();
            done_.push_back(t.name);
            if (result >= 0) ++labelled_;
            if (result > 0) ++flagged_;
            cv_.notify_all();
        }
    }
    // -1: not labelled, 0: labelled, 1: labelled and flagged.
    int label(const TakeRecord& t) {
        if (!t.audio_error.empty()) {
            warn_("take " + t.name + " not labelled (no sound: " + t.audio_error + ")");
            return -1;
        }
        try {
            const align::Alignment a = align::label_take(t.wav, t.text, options_);
            char score[32];
            std::snprintf(score, sizeof score, "%.2f", a.score);
            if (a.flagged) {
                warn_("take " + t.name + " FLAGGED (score " + score + "): " + a.reason + "; kept out of the corpus until accepted");
                return 1;
            }
            ui_("  labelled " + t.name + ": score " + score + ", ok");
            return 0;
        } catch (const std::exception& e) {
            warn_("take " + t.name + " not labelled: " + e.what());
            return -1;
        }
    }

    align::LabelOptions options_;
    Line ui_, warn_;
    mutable std::mutex mutex_;
    std::condition_variable cv_;
    std::deque<TakeRecord> queue_;
    std::vector<std::string> done_;
    std::string busy_;
    bool stop_ = false;
    int labelled_ = 0, flagged_ = 0;
    std::thread thread_;  // last: starts once the rest is built
};

// What a killed earlier run left in the folder, made whole again: a take cut short mid-take
// (its sidecar still says "partial") keeps what reached the disk — the C3D is rewritten whole,
// the WAV's header is set from its length, the sidecar says so — and stays listed under its
// prompt, which stays pending (a partial take is no take of the prompt); a take written but
// not yet in session.json is added to it. Returns the kept whole takes that have no labels
// yet (the labelling of a take runs after it is written, so a kill can come first).
std::vector<TakeRecord> recover_takes(const fs::path& dir, State& state, std::vector<std::string>* recovered,
                                      const std::function<void(const std::string&)>& warn) {
    const std::string suffix = ".take.json";
    std::vector<fs::path> sidecars;
    std::error_code ec;
    for (const auto& e : fs::directory_iterator(dir, ec)) {
        const std::string n = e.path().filename().string();
        if (n.size() > suffix.size() && n.compare(n.size() - suffix.size(), suffix.size(), suffix) == 0)
            sidecars.push_back(e.path());
    }
    std::sort(sidecars.begin(), sidecars.end());
    std::vector<TakeRecord> unlabelled;
    for (const fs::path& side : sidecars) {
        json j;
        try {
            j = replay::read_json_file(side);
        } catch (const Error& e) {
            warn(std::string(e.what()) + " (left as it is)");
            continue;
        }
        if (!j.is_object()) continue;
        const std::string name = side.filename().string().substr(0, side.filename().string().size() - suffix.size());
        const std::string text = j.value("text", "");
        PromptState* p = nullptr;
        const int k = j.value("prompt", -1);
        if (k >= 0 && k < static_cast<int>(state.prompts.size()) && state.prompts[static_cast<size_t>(k)].text == text)
            p = &state.prompts[static_cast<size_t>(k)];
        for (size_t i = 0; i < state.prompts.size() && !p; ++i)
            if (state.prompts[i].text == text) p = &state.prompts[i];
        if (!p) continue;  // a take of other prompts
        TakeRecord t;
        t.name = name;
        t.prompt = static_cast<int>(p - state.prompts.data());
        t.text = text;
        t.c3d = dir / (name + ".c3d");
        t.wav = dir / (name + ".wav");
        t.sidecar = side;
        t.audio_error = j.value("audio_error", "");
        t.partial = j.value("partial", false);
        const bool listed = std::find(p->takes.begin(), p->takes.end(), name) != p->takes.end();
        if (t.partial && !j.value("recovered", false)) {
            Take take;
            try {
                replay::C3dReadOptions ro;
                ro.warn = [](const std::string&) {};
                if (fs::exists(t.c3d)) take = replay::read_c3d(t.c3d, ro);
            } catch (const Error&) {
                take = Take{};
            }
            if (take.frame_count() == 0) {
                for (const fs::path& f : {t.c3d, t.wav, t.sidecar}) fs::remove(f, ec);
                warn("take " + name + " was cut short before any frame reached the disk (the session was killed); removed");
                if (listed) p->takes.erase(std::find(p->takes.begin(), p->takes.end(), name));
                continue;
            }
            std::int64_t samples = 0;
            if (fs::exists(t.wav)) {
                try {
                    samples = replay::repair_wav_header(t.wav);
                } catch (const Error& e) {
                    t.audio_error = std::string("the sound could not be recovered: ") + e.what();
                }
            } else {
                t.audio_error = "no sound reached the disk";
            }
            take.first_frame = 1;
            take.metadata["prompt"] = text;
            take.metadata["source"] = "mofrag session (recovered, partial)";
            replay::replace_file_bytes(t.c3d, replay::write_c3d_bytes(take));
            j["frames"] = take.frame_count();
            j["audio_samples"] = samples;
            j["recovered"] = true;
            if (!t.audio_error.empty()) j["audio_error"] = t.audio_error;
            replay::replace_file_bytes(side, j.dump(2) + "\n");
            warn("take " + name + " was cut short (the session was killed while recording it): " +
                 std::to_string(take.frame_count()) + " frames and " + std::to_string(samples) +
                 " audio samples recovered, kept marked partial");
            recovered->push_back(name);
        } else if (!listed) {
            recovered->push_back(name);
        }
        if (!listed) {
            p->takes.push_back(name);
            if (!t.partial && p->status == "pending") p->status = "recorded";
        }
        if (!t.partial && !j.value("retaken", false) && fs::exists(t.wav) && !fs::exists(align::label_files(t.wav).json))
            unlabelled.push_back(t);
    }
    return unlabelled;
}

// The take command of a command line: the session's keys (Enter toggles, n, r, s, m) or a
// command's own name (what a pedal's presses arrive as); std::nullopt for the others (a, q).
std::optional<TakeCommand> take_command_of(const std::string& c) {
    if (c.empty()) return TakeCommand::toggle;
    if (c == "n") return TakeCommand::next;
    if (c == "r") return TakeCommand::retake;
    if (c == "s") return TakeCommand::skip;
    if (c == "m") return TakeCommand::mark;
    return hardware::action_from_name(c);
}

}  // namespace

SessionSummary run_session(const SessionOptions& o, std::istream& input) {
    std::string why;
    if (!o.valid(&why)) throw UsageError(why);
    const std::vector<std::string> prompts = read_prompts(o.prompts);
    if (!o.add_to.empty() && !fs::exists(o.add_to / "units.mfdb"))
        throw UsageError("--add-to " + o.add_to.string() + ": no units.mfdb there (build the corpus first with `mofrag corpus build`)");
    // A pedal fails at once, before the feed is reached, and nothing is recorded without it.
    std::shared_ptr<hardware::UsbTrigger> trigger = o.trigger_device;
    if (!trigger && !o.trigger.empty()) trigger = hardware::open_trigger(o.trigger);
    // One monotonic clock stamps the frames, the sound and the video.
    SteadyClock clock;
    // A camera fails at once too: nothing is recorded without the video asked for.
    std::unique_ptr<hardware::ReferenceVideo> video;
    if (!o.video.empty())
        video = std::make_unique<hardware::ReferenceVideo>(
            o.video, clock, o.video_size.empty() ? hardware::VideoMode{} : hardware::parse_video_mode(o.video_size));
    else if (!o.video_size.empty())
        throw UsageError("--video-size needs --video");
    // The UI's lines come from this thread and the labelling worker; the newest are kept for
    // the monitor's session panel.
    std::mutex ui_mutex;
    std::deque<std::string> log;
    auto remember = [&](const std::string& line) {
        const auto b = line.find_first_not_of(' ');
        const std::string text = b == std::string::npos ? line : line.substr(b);
        // The panel shows the prompt and has the commands' buttons: their lines are not news.
        for (const char* skip : {"prompt ", "Enter start/stop", "speak to record"})
            if (text.rfind(skip, 0) == 0) return;
        log.push_back(text);
        while (log.size() > 8) log.pop_front();
    };
    auto ui = [&](const std::string& line) {
        std::lock_guard lock(ui_mutex);
        if (o.ui) o.ui(line);
        remember(line);
    };
    // The pedal's presses, as `record` and `view --feed` take them; its notes go to the screen.
    const std::function<std::vector<TakeCommand>()> pedal =
        trigger ? hardware::trigger_commands(trigger, ui) : std::function<std::vector<TakeCommand>()>{};
    auto warn = [&](const std::string& line) {
        std::lock_guard lock(ui_mutex);
        if (o.warn)
            o.warn(line);
        else
            std::cerr << "mofrag: warning: " << line << std::endl;
        remember("warning: " + line);
    };
    std::error_code ec;
    fs::create_directories(o.corpus, ec);
    if (!fs::is_directory(o.corpus)) throw IoError(o.corpus, "cannot create the corpus folder" + (ec ? ": " + ec.message() : std::string()));
    // One session per folder: a second process would pick the same take names and overwrite
    // the state file under the first. Held until the session returns (the kernel drops it if
    // the process dies).
    const replay::OutputLock folder_lock = replay::OutputLock::acquire(o.corpus, "session folder", /*is_folder=*/true);
    const fs::path state_file = o.corpus / "session.json";
    SessionSummary sum;
    State state = load_state(state_file, prompts, &sum.resumed);
    sum.prompts = static_cast<int>(prompts.size());
    auto save = [&] { replay::replace_file_bytes(state_file, state_json(state, o.prompts).dump(2) + "\n"); };
    const std::vector<TakeRecord> unlabelled = recover_takes(o.corpus, state, &sum.recovered, warn);
    if (!sum.recovered.empty()) save();
    // Labelling runs from here: the takes a killed run wrote but did not label go first.
    std::unique_ptr<Labeller> labeller;
    if (o.label) {
        labeller = std::make_unique<Labeller>(o.labelling, ui, warn);
        for (const TakeRecord& t : unlabelled) {
            ui("  labelling " + t.name + " (written in an earlier run, not labelled)");
            labeller->add(t);
        }
    }
    auto finish_labelling = [&] {
        if (!labeller) return;
        labeller->finish();
        sum.labelled = labeller->labelled();
        sum.flagged = labeller->flagged();
    };
    auto count = [&] {
        sum.recorded = static_cast<int>(std::count_if(state.prompts.begin(), state.prompts.end(),
                                                      [](const PromptState& p) { return p.status == "recorded"; }));
        sum.skipped = static_cast<int>(std::count_if(state.prompts.begin(), state.prompts.end(),
                                                     [](const PromptState& p) { return p.status == "skipped"; }));
        sum.finished = first_pending(state, 0) < 0;
    };
    int cur = first_pending(state, 0);
    sum.resumed_at = std::max(cur, 0);
    count();
    if (cur < 0) {
        ui("every prompt is recorded or skipped; nothing to do");
        finish_labelling();
        return sum;
    }

    // Audio first (a missing device is reported before anything else), then the feed; the
    // same monotonic clock stamps both.
    std::unique_ptr<AudioIn> audio;
    if (o.audio_in) {
        audio = std::make_unique<WavIn>(*o.audio_in, &clock);
        sum.audio_source = replay::json_path(*o.audio_in);
    } else {
        audio = std::make_unique<DeviceIn>(o.audio_device, o.audio_rate, &clock);
        sum.audio_source = "device " + o.audio_device;
    }
    // The session panel's state, rebuilt on this thread and read by the monitor's.
    std::mutex panel_mutex;
    std::shared_ptr<const SessionView> panel_view;
    bool recording = false;
    double take_started_s = 0;
    std::vector<double> marks;  // clock times of the marks in the take being recorded
    Feed feed(o, &clock);
    const std::string feed_line = "feed " + feed.address();
    live::RateMeter feed_rate;
    auto decorate = [&](ViewState& v) {
        const capture::ClientStats cs = feed.stats();
        v.feed.source = feed_line;
        v.feed.live = true;
        v.feed.rate_hz = feed_rate.update(clock.now_s(), static_cast<std::int64_t>(cs.frames));
        v.feed.connected = feed.connected();
        v.feed.nominal_rate_hz = feed.rate();
        v.feed.received = static_cast<std::int64_t>(cs.frames);
        v.feed.dropped = static_cast<std::int64_t>(cs.dropped);
        v.feed.reconnects = cs.connects > 1 ? static_cast<std::int64_t>(cs.connects - 1) : 0;
        {
            std::lock_guard lock(panel_mutex);
            v.session = panel_view;
        }
        if (v.session) {
            v.recording = v.session->recording;
            if (v.recording) v.recorded_frames = feed.sink().recorded();
        }
        if (!feed.face_note().empty()) v.status = "markers only: " + feed.face_note();
    };
    // The capture starts with the feed: the first sound and the first frame are stamped
    // within moments of each other, and nothing is held from before the motion exists.
    if (!feed.start(o, [&](double t) { audio->feed_started(t); }, decorate))
        throw Error("no feed at " + feed.address() + " (no frame within " + std::to_string(static_cast<int>(o.feed_timeout_s)) +
                    " s)");
    sum.feed_rate_hz = feed.rate();
    const double rate = feed.rate() > 0 ? feed.rate() : 120;
    if (o.monitor && !feed.face_note().empty()) warn("the monitor shows markers only: " + feed.face_note());
    save();

    Commands commands(input);
    Vad vad(o, *audio);
    std::uint64_t disconnects0 = 0;
    bool stalled = false;
    // The feed ended during the take: no frame for stall_s, the connection closed by the
    // server and not reopened, and the receive time of the last frame then.
    bool ended = false;
    double ended_last_s = 0;
    auto show = [&] {
        const auto& p = state.prompts[static_cast<size_t>(cur)];
        ui("prompt " + std::to_string(cur + 1) + "/" + std::to_string(prompts.size()) + ": " + p.text +
           (p.takes.empty() ? "" : "  (" + std::to_string(p.takes.size()) + " take(s))"));
        ui(o.vad ? "  speak to record · r retake · s skip · n next · a accept · q quit"
                 : "  Enter start/stop · r retake · s skip · n next · a accept · m mark · q quit");
    };
    auto publish_panel = [&] {
        if (!o.monitor) return;
        auto v = std::make_shared<SessionView>();
        v->prompt = cur;
        v->prompts = static_cast<int>(prompts.size());
        if (cur >= 0) {
            const auto& p = state.prompts[static_cast<size_t>(cur)];
            v->text = p.text;
            v->takes = static_cast<int>(p.takes.size());
        }
        v->recorded = sum.recorded;
        v->skipped = sum.skipped;
        v->recording = recording;
        v->take_s = recording ? clock.now_s() - take_started_s : 0;
        v->marks = recording ? static_cast<int>(marks.size()) : 0;
        v->vad = o.vad;
        v->finished = cur < 0;
        v->corpus = o.corpus.string();
        {
            std::lock_guard lock(ui_mutex);
            v->log.assign(log.begin(), log.end());
        }
        std::lock_guard lock(panel_mutex);
        panel_view = std::move(v);
    };
    std::string video_name;  // the take the video is being recorded for
    // The take being recorded: its name (reserved at its start by the sidecar that says
    // "partial" until the take is whole), and its sound as it is written.
    TakeRecord live_take;
    replay::WavStreamWriter take_wav;
    std::int64_t wav_next = 0;     // next sample frame of `audio` to write
    std::string take_write_error;  // why writing the take's sound failed ("" if it did not)
    auto provisional_sidecar = [&](const TakeRecord& t) {
        json j = {{"version", 1},          {"name", t.name},  {"prompt", t.prompt},
                  {"text", t.text},        {"feed", feed.address()}, {"rate_hz", rate},
                  {"audio", sum.audio_source}, {"audio_rate", t.audio_rate}, {"audio_offset_s", t.audio_offset_s},
                  {"motion_start_s", t.motion_start_s}, {"partial", true}, {"retaken", false}};
        replay::replace_file_bytes(t.sidecar, j.dump(2) + "\n");
    };
    // Writes the sound captured since the last call into NAME.wav, from the take's first
    // frame on (once it is known): a killed session loses at most the last poll of it.
    auto pump_audio = [&] {
        if (!take_write_error.empty() || !audio->error().empty()) return;
        try {
            if (!take_wav.is_open()) {
                const auto first = feed.sink().first_receive_s();
                if (!first) return;
                live_take.motion_start_s = feed.sink().first_frame_time_s(*first);
                wav_next = audio->frame_at(live_take.motion_start_s);
                live_take.audio_rate = audio->rate();
                live_take.audio_offset_s = audio->time_of(wav_next) - live_take.motion_start_s;
                take_wav.open(live_take.wav, audio->rate(), audio->channels());
                provisional_sidecar(live_take);
            }
            const std::int64_t n = audio->frames();
            if (n <= wav_next) return;
            const std::vector<std::int16_t> pcm = audio->samples(wav_next, n);
            const std::int64_t got = static_cast<std::int64_t>(pcm.size()) / audio->channels();
            take_wav.append(pcm.data(), got);
            wav_next += got;
        } catch (const Error& e) {
            take_write_error = e.what();
        }
    };
    // Starts a take `pre_roll_s` before clock time `at_s` (the command; a voice's onset).
    auto start_take = [&](double at_s) {
        if (!audio->error().empty()) throw Error(audio->error());
        live_take = TakeRecord{};
        live_take.name = take_name(o.corpus, cur);
        live_take.prompt = cur;
        live_take.text = state.prompts[static_cast<size_t>(cur)].text;
        live_take.c3d = o.corpus / (live_take.name + ".c3d");
        live_take.wav = o.corpus / (live_take.name + ".wav");
        live_take.sidecar = o.corpus / (live_take.name + ".take.json");
        take_write_error.clear();
        wav_next = 0;
        if (video) {
            video_name = live_take.name;
            video->start(o.corpus / (video_name + ".c3d"));
            if (!video->note().empty()) warn(video->note());
        }
        feed.sink().start(live_take.c3d, at_s - o.pre_roll_s);
        // After the video and the frames have started: the sidecar's write (a sync) must not
        // delay them.
        provisional_sidecar(live_take);
        marks.clear();
        take_started_s = at_s;
        disconnects0 = feed.disconnects();
        stalled = false;
        ended = false;
        recording = true;
        ui("  recording …");
    };
    // Stops the take and writes it whole; returns false if the take held no frame.
    auto stop_take = [&]() -> bool {
        recording = false;
        const SinkTake got = feed.sink().stop();
        if (video) video->stop();
        try {
            take_wav.close();
        } catch (const Error& e) {
            if (take_write_error.empty()) take_write_error = e.what();
        }
        // A frame after the end means the feed came back: it dropped, it did not end. The one
        // disconnect that ended the feed is no drop.
        const bool resumed = ended && feed.sink().last_receive_s() > ended_last_s;
        const bool feed_ended = ended && !resumed;
        const std::uint64_t closes = feed.disconnects() - disconnects0;
        const bool dropped = stalled || resumed || closes > (feed_ended ? 1u : 0u) || got.file.segments > 1;
        auto& p = state.prompts[static_cast<size_t>(cur)];
        TakeRecord t = live_take;
        auto remove_take = [&](const std::vector<fs::path>& more) {
            for (const fs::path& f : {t.c3d, t.wav, t.sidecar}) fs::remove(f, ec);
            for (const fs::path& f : more)
                if (!f.empty()) fs::remove(f, ec);
        };
        if (!got.error.empty() || !take_write_error.empty()) {
            if (video) video->discard();
            remove_take({});
            throw Error(!got.error.empty() ? got.error : take_write_error);
        }
        if (got.file.received == 0) {
            if (video) video->discard();
            remove_take({});
            warn("no frame arrived from " + feed.address() + " during the take; nothing written");
            return false;
        }
        t.received = got.appended;
        t.feed_dropped = dropped;
        t.feed_ended = feed_ended && !dropped;
        t.motion_start_s = feed.sink().first_frame_time_s(got.first_receive_s);
        t.pre_roll_s = std::max(0.0, take_started_s - t.motion_start_s);
        // The frames as the recorder wrote them: numbers never received are occluded frames,
        // a restarted feed's frames follow its outage (occluded) as a new segment.
        Take take;
        try {
            replay::C3dReadOptions ro;
            ro.warn = [](const std::string&) {};
            take = replay::read_c3d(t.c3d, ro);
        } catch (const Error&) {
            if (video) video->discard();
            remove_take({});
            throw;
        }
        take.first_frame = 1;
        t.frames = take.frame_count();
        for (double m : marks) {
            t.marks_s.push_back(std::max(0.0, m - t.motion_start_s));
            take.events.push_back({"Mark", "General", "marked during the take", t.marks_s.back()});
        }
        take.metadata["prompt"] = p.text;
        take.metadata["source"] = "mofrag session";
        // The audio over the take: from the first frame's time, as long as the frames.
        const int ar = audio->rate();
        const std::int64_t a0 = audio->frame_at(t.motion_start_s);
        const std::int64_t want = static_cast<std::int64_t>(std::llround(static_cast<double>(t.frames) * ar / rate));
        const double deadline = clock.now_s() + 1.0;  // let the device deliver the take's end
        while (audio->frames() < a0 + want && audio->error().empty() && clock.now_s() < deadline)
            std::this_thread::sleep_for(std::chrono::milliseconds(5));
        std::vector<std::int16_t> pcm = audio->samples(a0, a0 + want);
        t.audio_rate = ar;
        t.audio_samples = static_cast<std::int64_t>(pcm.size()) / audio->channels();
        t.audio_expected = want;
        t.audio_offset_s = audio->time_of(a0) - t.motion_start_s;
        if (!audio->error().empty())
            t.audio_error = audio->error();
        else if (t.audio_samples == 0)
            t.audio_error = "no audio was captured during the take";
        t.audio_short = t.audio_error.empty() && t.audio_samples < want;
        if (t.audio_samples > 0) {
            const Audio sound = capture::to_audio(pcm, ar, audio->channels());
            take.analog = replay::audio_as_analog(sound, rate, t.frames);
            t.analog_rate = static_cast<int>(take.analog->rate_hz);
        }
        const std::string c3d_bytes = replay::write_c3d_bytes(take);
        hardware::VideoRecordResult vr;
        try {
            if (video) {
                if (video_name != t.name) {
                    video->discard();
                    throw Error("take name changed while recording (" + video_name + " -> " + t.name + ")");
                }
                const hardware::TakeVideo tv = video->finish({t.motion_start_s, rate, take.first_frame, t.frames});
                vr = tv.video;
                t.video_frames = vr.frames_written;
                t.video_dropped = vr.frames_dropped;
                t.video_error = tv.problem;
                t.video = vr.file;
                t.video_table = tv.table;
            }
            // Each file is replaced whole: the take as recorded stays until its final form is on disk.
            replay::replace_file_bytes(t.c3d, c3d_bytes);
            if (t.audio_samples > 0) {
                const fs::path tmp = t.wav.string() + ".tmp";
                replay::write_wav_s16(tmp, pcm, ar, audio->channels());
                fs::rename(tmp, t.wav);
            } else {
                fs::remove(t.wav, ec);
            }
            replay::replace_file_bytes(t.sidecar, take_json(t, rate, feed.address(), sum.audio_source).dump(2) + "\n");
        } catch (const std::exception& e) {
            remove_take({t.video, t.video_table, vr.file, t.wav.string() + ".tmp"});
            if (dynamic_cast<const Error*>(&e)) throw;
            throw IoError(t.wav, e.what());
        }
        if (!p.takes.empty() && p.status == "recorded") {
            mark_retaken(o.corpus, p.takes.back(), t.name);
            sum.retaken.push_back(p.takes.back());
        }
        p.takes.push_back(t.name);
        p.status = "recorded";
        save();
        sum.takes.push_back(t);
        if (t.audio_short) ++sum.audio_short;
        ui("  wrote " + t.name + ": " + std::to_string(t.frames) + " frames, " + std::to_string(t.audio_samples) +
           " audio samples" + (t.feed_dropped ? " (feed dropped during the take: marked)" : "") +
           (t.feed_ended ? " (the feed ended during the take: marked)" : ""));
        if (t.feed_dropped) warn("feed " + feed.address() + " dropped during take " + t.name + " (kept, marked feed_dropped)");
        if (t.feed_ended)
            warn("the feed " + feed.address() + " ended during take " + t.name +
                 ": the server closed the connection after its last frame (kept, marked feed_ended)");
        if (t.audio_short) {
            char gap[32];
            std::snprintf(gap, sizeof gap, "%.2f", static_cast<double>(want - t.audio_samples) / ar);
            warn("take " + t.name + ": the sound ends " + gap + " s before the take (" + std::to_string(t.audio_samples) +
                 " of " + std::to_string(want) + " samples; kept, marked audio_short)");
        }
        if (!t.video_error.empty()) warn("take " + t.name + " video: " + t.video_error);
        else if (t.video_dropped > 0)
            warn("take " + t.name + " video: " + std::to_string(t.video_dropped) + " frame(s) dropped (the encoder fell behind)");
        if (o.on_take) o.on_take(t);
        if (labeller) labeller->add(t);
        if (!t.audio_error.empty()) throw Error(t.audio_error + " (take " + t.name + " written without sound, marked)");
        return true;
    };
    auto move_on = [&](int from) {
        cur = first_pending(state, from);
        state.current = std::max(cur, 0);
        save();
        count();
        if (cur >= 0)
            show();
        else
            ui("every prompt is recorded or skipped: " + std::to_string(sum.recorded) + " recorded, " +
               std::to_string(sum.skipped) + " skipped");
    };

    // Accepting: the take's label first, then the corpus (or the caller's hook).
    auto add_to_corpus = [&](const TakeRecord& t) {
        try {
            synth::AddOptions ao;
            ao.accept = true;  // accepting is the operator's word: a flagged take accepted on the key is added
            ao.rename = true;
            std::vector<std::string> warnings;
            const auto r = synth::add_to_corpus(o.add_to, {t.c3d}, ao, &warnings);
            for (const auto& w : warnings) warn(w);
            ui("  corpus: " + t.name + " added to " + o.add_to.string() + " as " + r.takes.at(0).name + ", diphones " +
               std::to_string(r.before.distinct_diphones) + " -> " + std::to_string(r.after.distinct_diphones));
            ++sum.added;
            return true;
        } catch (const Error& e) {
            warn("take " + t.name + " not added to " + o.add_to.string() + ": " + e.what());
            return false;
        }
    };
    auto accept = [&](const TakeRecord& t) {
        if (labeller) labeller->wait(t.name);
        if (o.on_accept) return o.on_accept(t);
        if (!o.add_to.empty()) return add_to_corpus(t);
        return true;
    };

    show();
    bool quit = false;
    std::deque<std::string> external;
    double panel_t = -1;
    while (!quit && (cur >= 0 || !o.end_of_input_quits)) {
        if (o.external_commands)
            for (auto& c : o.external_commands()) external.push_back(std::move(c));
        if (pedal)
            for (TakeCommand c : pedal()) external.emplace_back(hardware::action_name(c));
        if (o.panel)
            for (auto& c : o.panel->take()) external.push_back(std::move(c));
        if (o.monitor && clock.now_s() - panel_t >= 0.1) {
            publish_panel();
            panel_t = clock.now_s();
        }
        if (recording) pump_audio();
        std::optional<std::string> cmd;
        if (!external.empty()) {
            cmd = external.front();
            external.pop_front();
        } else {
            cmd = commands.next(0.02, o.end_of_input_quits);
        }
        if (cur < 0) {  // every prompt done; the monitor stays up until quit
            if (cmd && *cmd == "q") quit = true;
            else if (cmd) ui("  every prompt is recorded or skipped (q quits)");
            continue;
        }
        if (cmd) panel_t = -1;  // something may change: the panel follows at once
        if (recording) {
            const double last = feed.sink().last_receive_s();
            if (!stalled && !ended && clock.now_s() - std::max(last, take_started_s) > o.stall_s) {
                // Silence with the connection closed by the server during the take is the
                // feed's end (a served take that ran out); silence on an open connection, or
                // once the server has been lost and found again, is a stall.
                if (!feed.connected() && feed.disconnects() != disconnects0) {
                    ended = true;
                    ended_last_s = last;
                } else {
                    stalled = true;
                }
            }
        }
        if (!cmd) {
            if (o.vad) {
                if (!recording) {
                    const std::int64_t onset = vad.scan(true);
                    if (onset >= 0) {
                        start_take(audio->time_of(onset));
                        vad.reset_to(audio->frames());
                    }
                } else if (vad.scan(false) >= 0) {
                    stop_take();
                }
            }
            continue;
        }
        const std::string& c = *cmd;
        const std::optional<TakeCommand> tc = take_command_of(c);
        if (const std::optional<bool> on = tc ? recording_after(*tc, recording) : std::nullopt) {
            if (*on != recording) {
                if (recording) stop_take();
                else start_take(clock.now_s());
            }
        } else if (tc == TakeCommand::mark) {
            if (recording) {
                marks.push_back(clock.now_s());
                ui("  mark " + std::to_string(marks.size()));
            } else {
                ui("  mark: no take is being recorded");
            }
        } else if (tc == TakeCommand::retake) {
            if (recording) stop_take();
            start_take(clock.now_s());
        } else if (tc == TakeCommand::skip) {
            if (recording) stop_take();
            state.prompts[static_cast<size_t>(cur)].status = "skipped";
            move_on(cur + 1);
        } else if (tc == TakeCommand::next) {
            if (recording) stop_take();
            const int here = cur;
            cur = first_pending(state, here + 1);
            if (cur < 0 && state.prompts[static_cast<size_t>(here)].status == "pending") cur = here;
            state.current = std::max(cur, 0);
            save();
            count();
            if (cur >= 0) show();
        } else if (c == "a") {
            if (recording) stop_take();
            auto& p = state.prompts[static_cast<size_t>(cur)];
            if (p.takes.empty()) {
                ui("  nothing to accept: no take of this prompt yet");
            } else if (!sum.takes.empty() && sum.takes.back().name == p.takes.back()) {
                const bool ok = accept(sum.takes.back());
                if (ok) p.accepted = p.takes.back();
                save();
                ui(ok ? "  accepted " + p.takes.back() : "  " + p.takes.back() + " was not accepted");
            } else {
                ui("  " + p.takes.back() + " was recorded in an earlier run; accept it there or record a new take");
            }
        } else if (c == "q") {
            if (recording) stop_take();
            quit = true;
        } else {
            ui("  unknown command '" + c + "' (Enter, r, s, n, a, m, q)");
        }
        if (!recording && o.vad) vad.reset_to(audio->frames());
    }
    state.current = std::max(cur, 0);
    save();
    count();
    finish_labelling();
    feed.stop();
    // Frames the live path could not keep up with are gaps in the takes: never silently.
    sum.frames_lost = static_cast<std::int64_t>(feed.stats().queue_overflows);
    if (sum.frames_lost > 0) warn(capture::lost_frames_warning(sum.frames_lost, capture::ClientOptions{}.queue_frames));
    return sum;
}

std::string summary_json(const SessionSummary& s) {
    json j;
    j["prompts"] = s.prompts;
    j["resumed"] = s.resumed;
    j["resumed_at"] = s.resumed_at;
    j["recorded"] = s.recorded;
    j["skipped"] = s.skipped;
    j["finished"] = s.finished;
    j["feed_rate_hz"] = s.feed_rate_hz;
    j["audio"] = s.audio_source;
    j["retaken"] = s.retaken;
    j["labelled"] = s.labelled;
    j["flagged"] = s.flagged;
    j["added"] = s.added;
    j["audio_short"] = s.audio_short;
    j["frames_lost"] = s.frames_lost;
    j["recovered"] = s.recovered;
    j["takes"] = json::array();
    for (const auto& t : s.takes)
        j["takes"].push_back({{"name", t.name},
                              {"prompt", t.prompt},
                              {"text", t.text},
                              {"frames", t.frames},
                              {"received", t.received},
                              {"audio_rate", t.audio_rate},
                              {"audio_samples", t.audio_samples},
                              {"analog_rate", t.analog_rate},
                              {"audio_offset_s", t.audio_offset_s},
                              {"pre_roll_s", t.pre_roll_s},
                              {"feed_dropped", t.feed_dropped},
                              {"feed_ended", t.feed_ended},
                              {"audio_short", t.audio_short},
                              {"audio_expected", t.audio_expected},
                              {"video_frames", t.video_frames},
                              {"video_dropped", t.video_dropped},
                              {"c3d", replay::json_path(t.c3d)}});
    return j.dump(-1, ' ', false, json::error_handler_t::replace);
}

}  // namespace mofrag::session
