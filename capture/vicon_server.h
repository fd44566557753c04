#pragma once
// A Vicon DataStream-compatible TCP server: streams frame packets on a drift-free schedule to
// any number of clients, each in its own mode (ServerPush, ClientPull, ClientPullPreFetch).
#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "core/take.h"

namespace mofrag::capture {

/// What a server streams: for each frame of one pass, its due time and its packet bytes.
class FeedScript {
public:
    virtual ~FeedScript() = default;
    /// Frames in one pass (≥ 1).
    virtual std::int64_t frame_count() const = 0;
    /// Seconds from the start of a pass at which frame k (0 ≤ k < frame_count) is due.
    virtual double due_s(std::int64_t k) const = 0;
    /// Length of one pass, seconds (the next pass starts this long after the previous).
    virtual double pass_s() const = 0;
    /// Appends the whole packet of global tick n (pass n / frame_count) to `out`.
    virtual void packet(std::int64_t n, std::vector<std::uint8_t>& out) = 0;
};

/// A take served at `rate_hz` (0: the take's own rate) as subject `subject`. The frame rate
/// announced to clients (StreamInfo, what a recording is stamped with) is `announce_rate_hz`,
/// 0: the take's own rate, whatever pace it is served at (so `--rate` plays a take faster or
/// slower without restamping it); a take with no rate announces the pace.
std::unique_ptr<FeedScript> take_script(Take take, const std::string& subject, double rate_hz = 0,
                                        double announce_rate_hz = 0);

/// One packet of a recorded session with the time it was received (seconds, any origin).
struct TimedPacket {
    double time_s = 0;
    std::vector<std::uint8_t> bytes;  ///< a whole packet, header included
};
/// Re-serves recorded frame packets as they were, with their original relative timing.
std::unique_ptr<FeedScript> packet_script(std::vector<TimedPacket> packets);

/// Server settings.
struct ServerOptions {
    std::string host = "127.0.0.1";    ///< IPv4 address or name to bind (never wider than told)
    int port = 801;                    ///< TCP port; 0 picks a free one (see ViconServer::port())
    bool loop = false;                 ///< restart the script at its end (frame ids keep rising)
    double drop_probability = 0;       ///< fault injection: skip a frame with this probability
    double jitter_ms = 0;              ///< fault injection: delay each frame by U(0, jitter) ms
    double disconnect_every_s = 0;     ///< fault injection: close every connection this often
    int queue_frames = 16;             ///< per-client queue bound; the oldest frame is dropped
    std::uint64_t seed = 1;            ///< for drop and jitter
    std::size_t max_request_bytes = 4096;  ///< longer client packets drop the connection (requests are tiny)
    int max_clients = 64;              ///< connections beyond this are refused (closed at once, logged)
    double idle_timeout_s = 30;        ///< drop a client that neither sent nor was sent anything this long (0: never)
    /// Drop a client whose partial request is older than this, or that has sent no request this
    /// long after connecting (a silent socket would hold a max_clients slot), s (0: never).
    double request_timeout_s = 5;
    double send_timeout_s = 10;        ///< drop a client ("stalled") that takes no bytes for this long
    bool wait_client = false;          ///< start the script when the first client sends its first request
    /// Receives log lines (malformed requests, disconnects); default: stderr, rate-limited.
    std::function<void(const std::string&)> log;
    /// Called by the scheduler thread after frame tick n is handed to the clients, with the
    /// seconds it was due and the seconds it went out (both steady clock since start()).
    std::function<void(std::int64_t n, double due_s, double sent_s)> on_frame;
    bool valid(std::string* why) const;
};

/// Counters, all cumulative.
struct ServerStats {
    std::uint64_t clients_accepted = 0;
    std::uint64_t clients_active = 0;
    std::uint64_t frames_scheduled = 0;    ///< ticks that came due
    std::uint64_t frames_dropped = 0;      ///< skipped by --drop
    std::uint64_t packets_sent = 0;        ///< frame packets written to sockets (all clients)
    std::uint64_t queue_overflows = 0;     ///< frames dropped because a client's queue was full
    std::uint64_t malformed_requests = 0;  ///< connections dropped for a bad client packet
    std::uint64_t forced_disconnects = 0;  ///< connections closed by --disconnect-every
    std::uint64_t pings_echoed = 0;
    std::uint64_t pull_requests = 0;
    std::uint64_t prefetch_credits = 0;
    std::uint64_t clients_refused = 0;     ///< closed at once: max_clients were connected
    std::uint64_t idle_timeouts = 0;       ///< dropped by idle_timeout_s
    std::uint64_t request_timeouts = 0;    ///< dropped by request_timeout_s (partial or no request)
    std::uint64_t stalled = 0;             ///< dropped by send_timeout_s (not reading)
    std::uint64_t accept_errors = 0;       ///< accept failures for lack of resources (EMFILE, ...)
};

/// The server. start() binds and returns; frames flow on background threads until stop().
class ViconServer {
public:
    ViconServer(std::unique_ptr<FeedScript> script, ServerOptions options);
    ~ViconServer();  ///< stops
    ViconServer(const ViconServer&) = delete;
    ViconServer& operator=(const ViconServer&) = delete;

    /// Binds and listens, then starts the scheduler (frame 0 due now). Throws IoError
    /// (address in use, bad host) or UsageError (invalid options).
    void start();
    /// Port actually bound (after start()).
    int port() const { return port_; }
    /// Blocks until the script has been sent (never with loop) or stop() is called.
    /// Returns true if the script finished.
    bool wait(double timeout_s = -1);
    /// Blocks until every frame queued for a connected client has been written to its socket
    /// (or that client has gone), at most timeout_s. Returns true if nothing is left.
    bool drain(double timeout_s);
    /// True once the last frame of a non-looping script was handed out.
    bool finished() const { return finished_.load(); }
    /// True once the script runs (at start(), or at the first request with wait_client).
    bool started() const { return started_.load(); }
    /// Closes every connection and joins every thread. Safe to call twice.
    void stop();
    ServerStats stats() const;

private:
    struct Conn;
    struct Frame;
    void accept_loop();
    void schedule_loop();
    void conn_loop(std::shared_ptr<Conn> c);
    void log(const std::string& line);
    void reap();

    std::unique_ptr<FeedScript> script_;
    ServerOptions options_;
    int listen_fd_ = -1;
    int stop_pipe_[2] = {-1, -1};
    int port_ = 0;
    std::atomic<bool> stopping_{false};
    std::atomic<bool> finished_{false};
    std::atomic<bool> started_{false};
    std::thread accept_thread_, schedule_thread_;
    mutable std::mutex mutex_;  // guards conns_, latest_, finished wait
    std::condition_variable finished_cv_;
    std::vector<std::shared_ptr<Conn>> conns_;
    std::shared_ptr<const Frame> latest_;
    struct Counters;
    std::unique_ptr<Counters> counters_;
    std::mutex log_mutex_;
    double log_window_s_ = 0;
    int log_in_window_ = 0;
    double refused_logged_s_ = -1e9;  // accept thread only
    std::uint64_t refused_unlogged_ = 0;
};

}  // namespace mofrag::capture
