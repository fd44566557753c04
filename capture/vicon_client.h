#pragma once
// A Vicon DataStream client: connects to a Vicon system (or `mofrag serve`), negotiates,
// receives frames on a background thread and hands them out as MarkerFrames.
#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "capture/vicon_frames.h"
#include "core/clock.h"
#include "core/frame_source.h"

namespace mofrag::capture {

class SessionLogWriter;

/// How frames are requested (the SDK's stream modes).
enum class StreamMode { ServerPush, ClientPull, ClientPullPreFetch };
/// "push", "pull", "prefetch".
const char* mode_name(StreamMode m);
/// Inverse of mode_name; std::nullopt for anything else.
std::optional<StreamMode> mode_from_name(const std::string& name);

/// Splits "HOST[:PORT]" (port default 801). Throws UsageError for an empty host or bad port.
std::pair<std::string, int> parse_feed_address(const std::string& feed);

/// Client settings.
struct ClientOptions {
    std::string host = "127.0.0.1";
    int port = 801;
    StreamMode mode = StreamMode::ServerPush;
    /// Requests kept outstanding in pull / prefetch modes (1 is what the SDK does; more
    /// keeps up at high rates without missing ticks).
    int pipeline = 32;
    bool reconnect = true;             ///< reconnect after a disconnect (with back-off)
    double backoff_initial_s = 0.05;   ///< first retry delay; doubles up to backoff_max_s
    double backoff_max_s = 2.0;
    double connect_timeout_s = 2.0;
    /// Give up when no server has answered (sent its first packet) this long after start(),
    /// s; 0: keep trying. The client then ends (finished()) and failure() says why. An
    /// unknown host, or a refused first connect (nothing listens on the port), gives up at once.
    /// Once a server has answered, reconnects never give up.
    double feed_timeout_s = 0;
    double next_timeout_s = 1.0;       ///< how long next() waits for a frame
    int queue_frames = 1024;           ///< frames buffered for next(); the oldest are dropped
    std::uint32_t max_packet_bytes = 64u << 20;  ///< longer packets drop the connection
    double ping_every_s = 0.5;         ///< round-trip probes (0: never)
    const Clock* clock = nullptr;      ///< receive time stamps; default: steady since construction
    SessionLogWriter* session_log = nullptr;  ///< if set, every received packet is appended
    /// Log lines (disconnects, malformed packets); default stderr, rate-limited.
    std::function<void(const std::string&)> log;
    bool valid(std::string* why) const;
};

/// Counters, all cumulative.
struct ClientStats {
    std::uint64_t connect_attempts = 0;  ///< connects tried (successful or not)
    std::uint64_t connects = 0;          ///< successful connections
    std::uint64_t disconnects = 0;
    std::uint64_t packets = 0;           ///< packets received
    std::uint64_t bytes = 0;
    std::uint64_t frames = 0;            ///< frames accepted (in order, not duplicated)
    std::uint64_t dropped = 0;           ///< frame numbers skipped by the source
    std::uint64_t duplicates = 0;        ///< frames whose number was already received
    std::uint64_t out_of_order = 0;      ///< frames older than the newest received
    std::uint64_t malformed = 0;         ///< packets that failed to decode (connection dropped)
    std::uint64_t malformed_samples = 0; ///< marker samples with a NaN / infinite value (dropped: occluded)
    std::uint64_t queue_overflows = 0;   ///< frames dropped because next() was not called
    std::uint64_t gaps = 0;              ///< reconnects that left a gap in frame numbers
    std::uint64_t restarts = 0;          ///< reconnects after which the source numbered from lower again
    double outage_s = 0;                 ///< summed receive-time steps across reconnects, s
    double ping_rtt_ms = 0;              ///< last measured round trip, ms (0 if none)
};

/// A gap in the frame numbers: frames (after, before) exclusive were never received.
struct FrameGap {
    std::int64_t after = 0, before = 0;
    bool reconnect = false;  ///< true if the gap spans a reconnect
};

/// The client. A FrameSource: next() yields frames in order with index = frame number.
class ViconClient final : public FrameSource {
public:
    explicit ViconClient(ClientOptions options);
    ~ViconClient() override;  ///< stops
    ViconClient(const ViconClient&) = delete;
    ViconClient& operator=(const ViconClient&) = delete;

    /// Starts the receive thread (connects in the background). Throws UsageError.
    void start();
    /// Stops receiving and joins the thread; next() then drains what is queued.
    void stop();
    /// Blocks until connected and the first frame's layout is known, or timeout; true if so.
    bool wait_ready(double timeout_s);

    /// Layout as of the newest frame handed out (it may grow).
    const MarkerLayout& layout() const override { return layout_; }
    double rate_hz() const override;
    /// Next frame, waiting up to options.next_timeout_s; std::nullopt on timeout or end.
    std::optional<MarkerFrame> next() override;
    /// True if the frame last returned by next() starts a new segment: after a reconnect the
    /// source numbered its frames from below the last one received (a restarted server).
    bool restarted() const { return restarted_; }
    /// True once stopped (or disconnected without reconnect) and every frame was handed out.
    bool finished() const override;

    ClientStats stats() const;
    /// Gaps found so far (dropped frames and reconnects), in order.
    std::vector<FrameGap> gaps() const;
    bool connected() const { return connected_.load(); }
    /// Why the client gave up ("HOST:PORT: connection refused", "…: unknown host", "…: timed
    /// out"; see feed_timeout_s and reconnect), "" if it did not.
    std::string failure() const;

private:
    void run();
    /// Runs one connection until it ends; true if the server answered (sent its first packet).
    /// Before an answer, gives up at `answer_by_s` (own clock; < 0: never) and sets *silent.
    bool session(int fd, double answer_by_s = -1, bool* silent = nullptr);
    void log(const std::string& line);
    void accept_frame(MarkerFrame& frame);

    ClientOptions options_;
    SteadyClock own_clock_;
    const Clock* clock_;
    std::atomic<bool> stopping_{false}, connected_{false}, ended_{false}, ready_{false};
    std::thread thread_;
    int wake_pipe_[2] = {-1, -1};
    mutable std::mutex mutex_;  // guards queue_, stats_, gaps_, failure_, rate_, shared_layout_
    std::condition_variable cv_;
    struct Queued {
        MarkerFrame frame;
        bool restart = false;
    };
    std::deque<Queued> queue_;
    ClientStats stats_;
    std::vector<FrameGap> gaps_;
    std::string failure_;
    double rate_ = 0;
    MarkerLayout shared_layout_;  // copy of the assembler's layout for the consumer thread
    MarkerLayout layout_;         // consumer-side layout (updated in next())
    std::int64_t last_index_ = -1;  // newest frame number accepted (receive thread)
    double last_receive_s_ = 0;     // its receive time
    bool reconnected_ = false;
    bool restarted_ = false;        // consumer side: see restarted()
    FrameAssembler assembler_;
    double nonfinite_logged_s_ = -1e9;  // receive thread
    double log_window_s_ = 0;
    int log_in_window_ = 0;
};

}  // namespace mofrag::capture
