#pragma once
// The live path behind a monitor window: a take (played at its rate × speed, or following an
// audio clock) or a live feed, run through the engine on its own thread, with the monitor's
// controls (play / pause / step / seek / speed / record). Every frame goes through the
// cleaning chain; the face is deformed for the states that are published (≤ publish_hz).
#include <atomic>
#include <filesystem>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "core/clock.h"
#include "core/take.h"
#include "core/take_command.h"
#include "core/view_state.h"
#include "live/engine.h"
#include "live/sinks.h"
#include "live/stats.h"

namespace mofrag::live {

/// Playback position on wall time (a take without sound).
class WallPlayback final : public PlaybackClock {
public:
    explicit WallPlayback(const Clock* clock = nullptr) : clock_(clock ? clock : &own_) {}
    void set_playing(bool playing) noexcept override;
    void seek(double t_s) noexcept override;
    void set_speed(double speed) noexcept override;
    double position_s() const noexcept override;

private:
    SteadyClock own_;
    const Clock* clock_;
    mutable std::mutex mutex_;
    bool playing_ = false;
    double speed_ = 1, base_s_ = 0, since_ = 0;
};

/// Settings of a Player.
struct PlayerOptions {
    EngineOptions engine;
    std::shared_ptr<const deform::FaceBinding> face;  ///< null: markers only
    /// The binding file `face` came from, or "": a take without the binding's markers is
    /// then a FormatError rather than a markers-only view.
    std::string face_source;
    double publish_hz = 60;            ///< the UI aims at 60 fps: deforming faster is wasted
    std::filesystem::path record_dir = ".";
    std::optional<std::filesystem::path> record_path;  ///< record here instead of record_dir
    bool loop = true;                  ///< takes: start again at the end
    std::string source;                ///< one line for the panels ("take.c3d", "feed host:801")
    /// Polled on the player's thread between frames (never blocking): commands from a pedal
    /// (hardware::trigger_commands): toggle / start / stop the recording (recording_after),
    /// mark (a C3D event in the recording); the others are ignored.
    std::function<std::vector<TakeCommand>()> commands;
    /// Told when a recording starts and stops (the reference video beside it).
    RecordHooks record_hooks;
    /// The clock frames are stamped on (not owned; outlives the player); null: the player's
    /// own. A companion recording on the same clock shares the feed's time base.
    const Clock* clock = nullptr;
    /// A feed: give up when no server answers this long after start(), s (0: keep trying);
    /// feed_failure() then says why and on_feed_failure is called on the player's thread.
    double feed_timeout_s = 0;
    std::function<void(const std::string&)> on_feed_failure;
    /// More sinks on the engine (not owned; outlive the player), after the recorder and
    /// before the view: the solver and its network outputs. A feed whose face is markers
    /// only, or a sink whose begin() throws, ends the run: output_failure() says why.
    std::vector<Sink*> sinks;
};

class Player final : public ViewController {
public:
    using Publish = ViewSink::Publish;
    /// A take. `audio` (not owned, may be null) is the clock the take follows; the controls
    /// move it too; `audio_line` is what the panel says about it. Throws for a take without
    /// frames. A face that does not fit the take's markers leaves the view markers-only
    /// (face_note() says why).
    Player(Take take, PlayerOptions options, Publish publish, PlaybackClock* audio = nullptr,
           std::string audio_line = "");
    /// A live feed at host:port; connects in the background once started. A face that does
    /// not fit the feed's markers leaves the view markers-only, with the reason as status.
    Player(std::string host, int port, PlayerOptions options, Publish publish);
    ~Player() override;

    void start();
    void stop();
    void set_playing(bool playing) override { playing_.store(playing); }
    void step(int frames) override;
    void set_speed(double speed) override;
    void seek(std::int64_t position) override;
    void set_recording(bool on) override { record_.request(on); }

    /// The last recording ("" if none) and its error ("" if none).
    std::string recorded_path() const { return record_.path(); }
    std::string record_error() const { return record_.error(); }
    std::int64_t frames_processed() const { return processed_.load(); }
    /// A feed, after stop(): frames received but dropped unprocessed because the engine fell
    /// behind and the client's queue was full (ClientStats::queue_overflows).
    std::int64_t frames_lost() const { return frames_lost_.load(); }
    /// True once the engine (and its face) is built and frames are going through it.
    bool ready() const { return ready_.load(); }
    /// True once a frame received after ready() has gone through the engine: the frames
    /// queued while the face was set up are behind it, and the latency figures count.
    bool caught_up() const { return caught_up_.load(); }
    /// After stop(): the run's statistics, the published states' latency and build time.
    RunReport report() const;
    LatencySummary publish_latency() const;
    double mean_build_ms() const;
    /// Why the view is markers only ("" when the face is shown).
    std::string face_note() const;
    /// Why the feed could not be reached ("HOST:PORT: connection refused"), "" if it was.
    std::string feed_failure() const;
    /// Why PlayerOptions::sinks could not run on the feed, "" if they did.
    std::string output_failure() const;

private:
    void run_take();
    void run_feed();
    void poll_commands();
    void add_sinks(Engine& engine, ViewSink& view);

    PlayerOptions options_;
    Publish publish_;
    SteadyClock own_clock_;
    const Clock* clock_;
    // take
    std::optional<Take> take_;
    std::unique_ptr<Engine> engine_;
    WallPlayback wall_;
    PlaybackClock* playback_ = nullptr;
    std::string audio_line_;
    // feed
    std::string host_;
    int port_ = 0;

    RecordSink record_;
    StatsSink stats_;
    std::unique_ptr<ViewSink> view_;
    std::atomic<bool> stop_{false}, playing_{true}, ready_{false}, caught_up_{false};
    std::atomic<double> speed_{1.0};
    std::atomic<std::int64_t> seek_to_{-1};
    std::atomic<int> step_{0};
    std::atomic<std::int64_t> processed_{0}, frames_lost_{0};
    std::thread thread_;
    mutable std::mutex mutex_;  // face_note_, report_
    std::string face_note_;
    std::string feed_failure_;
    std::string output_failure_;
};

}  // namespace mofrag::live
