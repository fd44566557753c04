#include "live/player.h"

#include <algorithm>
#include <chrono>
#include <cmath>

#include "core/error.h"
#include "live/faces.h"
#include "live/sources.h"
#include "live/stats.h"

namespace mofrag::live {

void WallPlayback::set_playing(bool playing) noexcept {
    std::lock_guard lock(mutex_);
    if (playing == playing_) return;
    const double now = clock_->now_s();
    if (playing_) base_s_ += (now - since_) * speed_;
    since_ = now;
    playing_ = playing;
}

void WallPlayback::seek(double t_s) noexcept {
    std::lock_guard lock(mutex_);
    base_s_ = std::max(0.0, t_s);
    since_ = clock_->now_s();
}

void WallPlayback::set_speed(double speed) noexcept {
    std::lock_guard lock(mutex_);
    const double now = clock_->now_s();
    if (playing_) base_s_ += (now - since_) * speed_;
    since_ = now;
    speed_ = speed;
}

double WallPlayback::position_s() const noexcept {
    std::lock_guard lock(mutex_);
    return playing_ ? base_s_ + (clock_->now_s() - since_) * speed_ : base_s_;
}

namespace {

// The playback position as a clock, for pacing a take source.
class PlaybackTime final : public Clock {
public:
    explicit PlaybackTime(const PlaybackClock& p) : p_(p) {}
    double now_s() const override { return p_.position_s(); }

private:
    const PlaybackClock& p_;
};

}  // namespace

Player::Player(Take take, PlayerOptions options, Publish publish, PlaybackClock* audio, std::string audio_line)
    : options_(std::move(options)),
      publish_(std::move(publish)),
      clock_(options_.clock ? options_.clock : &own_clock_),
      wall_(clock_),
      playback_(audio ? audio : &wall_),
      audio_line_(std::move(audio_line)),
      record_(options_.record_dir, options_.record_path, false, options_.record_hooks) {
    if (take.frames.empty()) throw Error(options_.source + ": the take has no frames");
    if (!(take.rate_hz > 0)) take.rate_hz = 60;
    if (options_.face && !options_.face_source.empty())
        require_face_markers(*options_.face, take.layout, options_.source, options_.face_source);
    engine_ = make_engine(take.layout, take.rate_hz, options_.engine, options_.face, clock_, &face_note_);
    if (engine_->face()) check_take_on_face(engine_->face()->binding(), take);  // not a torn head
    take_ = std::move(take);
}

Player::Player(std::string host, int port, PlayerOptions options, Publish publish)
    : options_(std::move(options)),
      publish_(std::move(publish)),
      clock_(options_.clock ? options_.clock : &own_clock_),
      wall_(clock_),
      host_(std::move(host)),
      port_(port),
      record_(options_.record_dir, options_.record_path, false, options_.record_hooks) {}

Player::~Player() { stop(); }

void Player::start() {
    stop_ = false;
    thread_ = std::thread([this] { take_ ? run_take() : run_feed(); });
}

void Player::stop() {
    stop_ = true;
    if (thread_.joinable()) thread_.join();
}

void Player::step(int frames) {
    playing_ = false;
    step_.fetch_add(frames);
}

void Player::set_speed(double speed) { speed_.store(std::clamp(speed, 0.05, 16.0)); }

void Player::seek(std::int64_t position) { seek_to_.store(std::max<std::int64_t>(0, position)); }

RunReport Player::report() const { return stats_.report(); }

LatencySummary Player::publish_latency() const { return view_ ? view_->latency() : LatencySummary{}; }

double Player::mean_build_ms() const { return view_ ? view_->mean_build_ms() : 0; }

std::string Player::face_note() const {
    std::lock_guard lock(mutex_);
    return face_note_;
}

std::string Player::feed_failure() const {
    std::lock_guard lock(mutex_);
    return feed_failure_;
}

std::string Player::output_failure() const {
    std::lock_guard lock(mutex_);
    return output_failure_;
}

void Player::poll_commands() {
    if (!options_.commands) return;
    for (const TakeCommand c : options_.commands()) {
        if (const std::optional<bool> on = recording_after(c, record_.recording())) record_.request(*on);
        else if (c == TakeCommand::mark) record_.request_mark();
    }
}

void Player::add_sinks(Engine& engine, ViewSink& view) {
    engine.add_sink(&stats_);
    engine.add_sink(&record_);
    for (Sink* s : options_.sinks) engine.add_sink(s);
    engine.add_sink(&view);
    stats_.begin(engine);
    record_.begin(engine);
    for (Sink* s : options_.sinks) s->begin(engine);
    view.begin(engine);
}

void Player::run_take() {
    Engine& engine = *engine_;
    const Take& take = *take_;
    const std::int64_t n = take.frame_count();
    const double rate = take.rate_hz;
    PlaybackTime timeline(*playback_);
    Pacing pacing;
    pacing.paced = true;
    pacing.clock = &timeline;
    pacing.origin_s = 0;  // row 0 is due at playback second 0
    pacing.stamp_clock = clock_;
    TakeSource source(take, pacing);
    std::int64_t shown = -1;
    bool playing = playing_.load();
    double speed = speed_.load();
    // Frames per wall second, over about a second, for the panel.
    double rate_t0 = clock_->now_s(), measured_hz = 0;
    std::int64_t rate_frames = 0;
    playback_->set_speed(speed);
    playback_->seek(0);
    playback_->set_playing(playing);
    auto decorate = [&](ViewState& v) {
        v.feed.source = options_.source;
        v.feed.received = processed_.load();
        v.feed.rate_hz = measured_hz;
        v.frame_count = n;
        v.position = std::max<std::int64_t>(0, source.position() - 1);
        v.rate_hz = rate;
        v.playing = playing_.load();
        v.speed = speed_.load();
        v.recording = record_.recording();
        v.record_path = record_.path();
        v.recorded_frames = record_.frames();
        v.audio = audio_line_;
    };
    view_ = std::make_unique<ViewSink>(publish_, options_.publish_hz, decorate);
    add_sinks(engine, *view_);
    ready_ = true;
    caught_up_ = true;  // a take has no backlog
    auto jump = [&](std::int64_t row) {
        row = std::clamp<std::int64_t>(row, 0, n - 1);
        playback_->seek(static_cast<double>(row) / rate);
        if (row != shown + 1) engine.reset();  // a jump: the filters start again
        source.seek(row);
        view_->force_next();
    };
    while (!stop_) {
        const std::int64_t s = seek_to_.exchange(-1);
        if (s >= 0) jump(s);
        const int st = step_.exchange(0);
        if (st != 0) jump(std::max<std::int64_t>(0, shown) + st);
        if (playing != playing_.load() || speed != speed_.load()) {
            playing = playing_.load();
            speed = speed_.load();
            playback_->set_speed(speed);
            playback_->set_playing(playing);
            view_->force_next();
            if (shown >= 0 && !playing) {
                // Same frame, new controls: republish so that the buttons follow.
                if (auto last = view_->last()) {
                    auto v = std::make_shared<ViewState>(*last);
                    decorate(*v);
                    publish_(v);
                }
            }
        }
        std::optional<MarkerFrame> f;
        if (playing || st != 0 || s >= 0) {
            // Paused, a step or seek hands out exactly the frame jumped to.
            f = playing ? source.next() : source.next_now();
        } else {
            std::this_thread::sleep_for(std::chrono::milliseconds(5));
        }
        if (f) {
            const double now = clock_->now_s();
            ++rate_frames;
            if (now - rate_t0 >= 1.0) {
                measured_hz = static_cast<double>(rate_frames) / (now - rate_t0);
                rate_frames = 0;
                rate_t0 = now;
            }
            processed_.fetch_add(1);
            engine.process(*f);
            shown = source.position() - 1;
            continue;
        }
        if (source.finished() && playing) {
            if (options_.loop) {
                playback_->seek(0);
                source.seek(0);
                engine.reset();
                stats_.reset();
                view_->reset_statistics();
                shown = -1;
            } else {
                playing_ = false;
                playing = false;
                playback_->set_playing(false);
            }
        }
    }
    record_.end();
}

void Player::run_feed() {
    auto client = open_feed(host_, port_, clock_, nullptr, [](const std::string&) {}, options_.feed_timeout_s);
    std::string source = "feed ";  // appended piecewise: operator+ chains trip a GCC 12 -Wrestrict false positive
    source.append(host_).append(":").append(std::to_string(port_));
    while (!stop_ && !client->wait_ready(0.2)) {
        if (!client->finished()) continue;
        // No server answered (feed_timeout_s): said once, for the monitor to close on.
        std::string why = client->failure();
        if (why.empty()) why = source.substr(5) + ": the feed ended before its first frame";
        {
            std::lock_guard lock(mutex_);
            feed_failure_ = why;
        }
        if (options_.on_feed_failure) options_.on_feed_failure(why);
        return;
    }
    if (stop_) return;
    // The first frame fixes the layout the face and the chain are built for.
    std::optional<MarkerFrame> first;
    while (!stop_ && !first) first = client->next();
    if (!first) return;
    {
        std::string note;
        engine_ = make_engine(client->layout(), client->rate_hz(), options_.engine, options_.face, clock_, &note);
        std::lock_guard lock(mutex_);
        face_note_ = note;
    }
    Engine& engine = *engine_;
    const std::uint64_t connects0 = 1;
    const std::string note = face_note();
    RateMeter rate;
    auto decorate = [&](ViewState& v) {
        const capture::ClientStats cs = client->stats();
        v.feed.source = source;
        v.feed.live = true;
        v.feed.rate_hz = rate.update(clock_->now_s(), static_cast<std::int64_t>(cs.frames));
        v.feed.connected = client->connected();
        v.feed.nominal_rate_hz = client->rate_hz();
        v.feed.received = static_cast<std::int64_t>(cs.frames);
        v.feed.dropped = static_cast<std::int64_t>(cs.dropped);
        v.feed.reconnects = cs.connects > connects0 ? static_cast<std::int64_t>(cs.connects - connects0) : 0;
        v.recording = record_.recording();
        v.record_path = record_.path();
        v.recorded_frames = record_.frames();
        if (!note.empty()) v.status = "markers only: " + note;
    };
    view_ = std::make_unique<ViewSink>(publish_, options_.publish_hz, decorate);
    try {
        if (!options_.sinks.empty() && !engine.face()) throw Error(source.substr(5) + ": the face does not fit the feed (" + note + ")");
        add_sinks(engine, *view_);
    } catch (const std::exception& e) {
        // An output that cannot run on this feed (the solver without its face): said once,
        // for the monitor to close on, as a feed that cannot be reached is.
        {
            std::lock_guard lock(mutex_);
            output_failure_ = e.what();
        }
        if (options_.on_feed_failure) options_.on_feed_failure(e.what());
        client->stop();
        return;
    }
    // Frames queued while the face was being set up are processed but left out of the
    // latency figures: they measure the set-up, not the live path.
    const double ready = clock_->now_s();
    stats_.count_latency_from(ready);
    view_->count_latency_from(ready);
    ready_ = true;
    std::optional<MarkerFrame> pending = std::move(first);
    bool shown_connected = true;
    while (!stop_) {
        std::optional<MarkerFrame> f = pending ? std::move(pending) : client->next();
        pending.reset();
        if (!f) {
            if (client->finished()) break;
            auto last = view_->last();
            if (last && shown_connected != client->connected()) {
                auto v = std::make_shared<ViewState>(*last);  // show the drop while it lasts
                shown_connected = client->connected();
                v->feed.connected = shown_connected;
                v->status = shown_connected ? "" : "feed lost, reconnecting";
                publish_(v);
            }
            continue;
        }
        shown_connected = true;
        poll_commands();
        const double received = f->receive_time_s;
        engine.process(*f);
        processed_.fetch_add(1);
        if (received >= ready) caught_up_.store(true);
    }
    record_.end();
    client->stop();
    frames_lost_.store(static_cast<std::int64_t>(client->stats().queue_overflows));
}

}  // namespace mofrag::live
