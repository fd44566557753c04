#include "capture/vicon_server.h"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netdb.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/eventfd.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <deque>
#include <random>
#include <system_error>

#include "capture/vicon_frames.h"
#include "capture/vicon_wire.h"
#include "core/error.h"

namespace mofrag::capture {

namespace {

using SteadyTime = std::chrono::steady_clock::time_point;

class TakeScript final : public FeedScript {
public:
    TakeScript(Take take, const std::string& subject, double rate_hz, double announce_rate_hz)
        : take_(std::move(take)), rate_hz_(rate_hz), encoder_(take_, subject, announce_rate_hz) {}
    std::int64_t frame_count() const override { return take_.frame_count(); }
    double due_s(std::int64_t k) const override { return static_cast<double>(k) / rate_hz_; }
    double pass_s() const override { return static_cast<double>(take_.frame_count()) / rate_hz_; }
    void packet(std::int64_t n, std::vector<std::uint8_t>& out) override { encoder_.encode(n, out); }

private:
    Take take_;
    double rate_hz_;
    TakeFrameEncoder encoder_;  // refers to take_, declared after it
};

class PacketScript final : public FeedScript {
public:
    explicit PacketScript(std::vector<TimedPacket> packets) : packets_(std::move(packets)) {
        MOFRAG_ASSERT(!packets_.empty());
        const double t0 = packets_.front().time_s;
        const double span = packets_.back().time_s - t0;
        const auto n = static_cast<double>(packets_.size());
        pass_s_ = packets_.size() > 1 ? span * n / (n - 1) : 1.0;
        for (auto& p : packets_) p.time_s -= t0;
    }
    std::int64_t frame_count() const override { return static_cast<std::int64_t>(packets_.size()); }
    double due_s(std::int64_t k) const override { return packets_[static_cast<std::size_t>(k)].time_s; }
    double pass_s() const override { return pass_s_; }
    void packet(std::int64_t n, std::vector<std::uint8_t>& out) override {
        const auto& b = packets_[static_cast<std::size_t>(n % frame_count())].bytes;
        out.insert(out.end(), b.begin(), b.end());
    }

private:
    std::vector<TimedPacket> packets_;
    double pass_s_ = 1;
};

std::string peer_name(const sockaddr_in& a) {
    char buf[INET_ADDRSTRLEN] = {0};
    inet_ntop(AF_INET, &a.sin_addr, buf, sizeof buf);
    return std::string(buf) + ":" + std::to_string(ntohs(a.sin_port));
}

enum class Sent { Ok, Stalled, Closed };

// Writes all of `n` bytes: Stalled when no progress was possible for `timeout_ms` (a client
// that does not read), Closed on a socket error (the client went away).
Sent send_all(int fd, const std::uint8_t* p, std::size_t n, int timeout_ms) {
    while (n > 0) {
        const ssize_t w = ::send(fd, p, n, MSG_NOSIGNAL | MSG_DONTWAIT);
        if (w > 0) {
            p += w;
            n -= static_cast<std::size_t>(w);
            continue;
        }
        if (w < 0 && errno == EINTR) continue;
        if (w < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) {
            pollfd pf{fd, POLLOUT, 0};
            const int r = ::poll(&pf, 1, timeout_ms);
            if (r < 0 && errno == EINTR) continue;
            if (r == 0) return Sent::Stalled;
            if (r < 0 || (pf.revents & (POLLERR | POLLHUP | POLLNVAL))) return Sent::Closed;
            continue;
        }
        return Sent::Closed;
    }
    return Sent::Ok;
}

double steady_s() {
    return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

// Out of descriptors or memory: accepting again at once would only fail again.
bool resource_error(int e) { return e == EMFILE || e == ENFILE || e == ENOBUFS || e == ENOMEM; }

}  // namespace

std::unique_ptr<FeedScript> take_script(Take take, const std::string& subject, double rate_hz,
                                        double announce_rate_hz) {
    if (take.frame_count() <= 0) throw UsageError("cannot serve a take with no frames");
    const double rate = rate_hz > 0 ? rate_hz : take.rate_hz;
    if (!(rate > 0) || !std::isfinite(rate)) throw UsageError("the take has no frame rate: give --rate");
    if (announce_rate_hz < 0 || !std::isfinite(announce_rate_hz)) throw UsageError("announced rate must be > 0");
    double announce = announce_rate_hz > 0 ? announce_rate_hz : take.rate_hz;
    if (!(announce > 0) || !std::isfinite(announce)) announce = rate;
    return std::make_unique<TakeScript>(std::move(take), subject, rate, announce);
}

std::unique_ptr<FeedScript> packet_script(std::vector<TimedPacket> packets) {
    if (packets.empty()) throw UsageError("no frame packets to serve");
    return std::make_unique<PacketScript>(std::move(packets));
}

bool ServerOptions::valid(std::string* why) const {
    auto bad = [why](const char* m) {
        if (why) *why = m;
        return false;
    };
    if (host.empty()) return bad("host must not be empty");
    if (port < 0 || port > 65535) return bad("port must be in 0..65535");
    if (!(drop_probability >= 0 && drop_probability < 1)) return bad("drop probability must be in [0, 1)");
    if (!(jitter_ms >= 0 && jitter_ms <= 10000)) return bad("jitter must be in [0, 10000] ms");
    if (!(disconnect_every_s >= 0) || !std::isfinite(disconnect_every_s))
        return bad("disconnect-every must be ≥ 0 s");
    if (queue_frames < 1 || queue_frames > 100000) return bad("queue bound must be in 1..100000 frames");
    if (max_request_bytes < 64 || max_request_bytes > (1u << 20)) return bad("max request size must be in 64..1048576 bytes");
    if (max_clients < 1 || max_clients > 100000) return bad("max clients must be in 1..100000");
    if (!(idle_timeout_s >= 0) || !std::isfinite(idle_timeout_s)) return bad("idle timeout must be ≥ 0 s");
    if (!(request_timeout_s >= 0) || !std::isfinite(request_timeout_s)) return bad("request timeout must be ≥ 0 s");
    if (!(send_timeout_s > 0 && send_timeout_s <= 3600)) return bad("send timeout must be in (0, 3600] s");
    return true;
}

struct ViconServer::Frame {
    std::int64_t n = 0;
    std::vector<std::uint8_t> bytes;
};

struct ViconServer::Counters {
    std::atomic<std::uint64_t> accepted{0}, active{0}, scheduled{0}, dropped{0}, sent{0}, overflows{0},
        malformed{0}, forced{0}, pings{0}, pulls{0}, credits{0}, refused{0}, idle{0}, request_timeouts{0},
        stalled{0}, accept_errors{0};
};

struct ViconServer::Conn {
    int fd = -1;
    int wake_fd = -1;
    std::string peer;
    std::thread thread;
    std::mutex m;  // guards the fields below
    std::deque<std::shared_ptr<const Frame>> queue;
    std::vector<std::vector<std::uint8_t>> control;  // ping echoes
    bool push = false;
    int pending_pulls = 0;
    std::uint64_t credit = 0;
    std::int64_t last_n = -1;  // tick of the newest frame queued for this client
    std::size_t in_flight = 0;  // frames taken from the queue and not yet written
    std::atomic<bool> exited{false};

    void wake() const {
        const std::uint64_t one = 1;
        [[maybe_unused]] auto r = ::write(wake_fd, &one, sizeof one);
    }
    // Queues `f` if this client wants it; caller holds m.
    bool offer(const std::shared_ptr<const Frame>& f, int bound, Counters& k) {
        if (f->n <= last_n) return false;
        if (push) {
        } else if (pending_pulls > 0) {
            --pending_pulls;
        } else if (credit > 0) {
            --credit;
        } else {
            return false;
        }
        while (static_cast<int>(queue.size()) >= bound) {
            queue.pop_front();
            ++k.overflows;
        }
        queue.push_back(f);
        last_n = f->n;
        return true;
    }
};

ViconServer::ViconServer(std::unique_ptr<FeedScript> script, ServerOptions options)
    : script_(std::move(script)), options_(std::move(options)), counters_(std::make_unique<Counters>()) {
    MOFRAG_ASSERT(script_ && script_->frame_count() > 0);
}

ViconServer::~ViconServer() { stop(); }

void ViconServer::log(const std::string& line) {
    if (options_.log) {
        options_.log(line);
        return;
    }
    // Rate-limited: at most 20 lines per second reach stderr.
    std::lock_guard lock(log_mutex_);
    const double now = std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
    if (now - log_window_s_ >= 1.0) {
        log_window_s_ = now;
        log_in_window_ = 0;
    }
    if (++log_in_window_ <= 20) std::fprintf(stderr, "mofrag: serve: %s\n", line.c_str());
}

void ViconServer::start() {
    std::string why;
    if (!options_.valid(&why)) throw UsageError(why);
    sockaddr_in addr{};
    addr.sin_family = AF_INET;
    addr.sin_port = htons(static_cast<std::uint16_t>(options_.port));
    if (inet_pton(AF_INET, options_.host.c_str(), &addr.sin_addr) != 1) {
        addrinfo hints{}, *res = nullptr;
        hints.ai_family = AF_INET;
        hints.ai_socktype = SOCK_STREAM;
        if (getaddrinfo(options_.host.c_str(), nullptr, &hints, &res) != 0 || !res)
            throw IoError(options_.host, "cannot resolve host to an IPv4 address");
        addr.sin_addr = reinterpret_cast<sockaddr_in*>(res->ai_addr)->sin_addr;
        freeaddrinfo(res);
    }
    listen_fd_ = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
    if (listen_fd_ < 0) throw IoError(options_.host, std::string("socket: ") + std::strerror(errno));
    int one = 1;
    ::setsockopt(listen_fd_, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
    const std::string where = options_.host + ":" + std::to_string(options_.port);
    if (::bind(listen_fd_, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0) {
        const int e = errno;
        ::close(listen_fd_);
        listen_fd_ = -1;
        throw IoError(where, std::string("cannot bind: ") + std::strerror(e));
    }
    if (::listen(listen_fd_, 64) != 0) {
        const int e = errno;
        ::close(listen_fd_);
        listen_fd_ = -1;
        throw IoError(where, std::string("cannot listen: ") + std::strerror(e));
    }
    socklen_t len = sizeof addr;
    ::getsockname(listen_fd_, reinterpret_cast<sockaddr*>(&addr), &len);
    port_ = ntohs(addr.sin_port);
    if (::pipe2(stop_pipe_, O_CLOEXEC) != 0) throw IoError(where, "pipe failed");
    accept_thread_ = std::thread([this] { accept_loop(); });
    schedule_thread_ = std::thread([this] { schedule_loop(); });
}

void ViconServer::accept_loop() {
    double backoff_s = 0;       // > 0 while accept() fails for lack of resources
    bool starved_logged = false;
    while (!stopping_.load()) {
        pollfd pf[2] = {{listen_fd_, POLLIN, 0}, {stop_pipe_[0], POLLIN, 0}};
        // While starved, wait out the back-off without looking at the listening socket (it
        // stays readable, and accept() would fail again at once).
        const int r = backoff_s > 0 ? ::poll(pf + 1, 1, static_cast<int>(backoff_s * 1000)) : ::poll(pf, 2, 200);
        reap();
        if (r < 0) continue;
        if (pf[1].revents) break;
        if (backoff_s > 0 && r == 0) {
            // Try again below; the back-off grows while the failures last.
        } else if (r <= 0 || !(pf[0].revents & POLLIN)) {
            continue;
        }
        sockaddr_in peer{};
        socklen_t len = sizeof peer;
        const int fd = ::accept4(listen_fd_, reinterpret_cast<sockaddr*>(&peer), &len, SOCK_CLOEXEC);
        auto starved = [&](int e) {
            ++counters_->accept_errors;
            backoff_s = backoff_s > 0 ? std::min(backoff_s * 2, 1.0) : 0.05;
            if (!starved_logged) {
                starved_logged = true;
                log(std::string("cannot accept connections: ") + std::strerror(e) + " (" +
                    std::to_string(counters_->active.load()) + " clients connected); backing off");
            }
        };
        if (fd < 0) {
            const int e = errno;
            if (resource_error(e)) starved(e);
            continue;
        }
        const int wake = ::eventfd(0, EFD_CLOEXEC | EFD_NONBLOCK);
        if (wake < 0) {
            const int e = errno;
            ::close(fd);
            starved(e);
            continue;
        }
        if (backoff_s > 0) {
            backoff_s = 0;
            if (starved_logged) log("accepting connections again");
            starved_logged = false;
        }
        const std::string name = peer_name(peer);
        std::size_t live = 0;
        {
            std::lock_guard lock(mutex_);
            for (const auto& c : conns_) live += c->exited.load() ? 0 : 1;
        }
        if (live >= static_cast<std::size_t>(options_.max_clients)) {
            ::close(fd);
            ::close(wake);
            ++counters_->refused;
            // One line per 5 s at most, whatever the connection storm.
            const double now = steady_s();
            if (now - refused_logged_s_ >= 5.0) {
                log("refused " + name + ": " + std::to_string(options_.max_clients) + " clients connected (max clients)" +
                    (refused_unlogged_ > 0 ? "; " + std::to_string(refused_unlogged_) + " more refused before" : ""));
                refused_logged_s_ = now;
                refused_unlogged_ = 0;
            } else {
                ++refused_unlogged_;
            }
            continue;
        }
        int one = 1;
        ::setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
        auto c = std::make_shared<Conn>();
        c->fd = fd;
        c->wake_fd = wake;
        c->peer = name;
        ++counters_->accepted;
        ++counters_->active;
        {
            std::lock_guard lock(mutex_);
            conns_.push_back(c);
        }
        try {
            c->thread = std::thread([this, c] { conn_loop(c); });
        } catch (const std::system_error& e) {
            // No thread to serve it: reap() closes it like any connection that ended.
            c->exited.store(true);
            starved(EAGAIN);
        }
    }
}

void ViconServer::reap() {
    std::vector<std::shared_ptr<Conn>> gone;
    {
        std::lock_guard lock(mutex_);
        for (auto it = conns_.begin(); it != conns_.end();) {
            if ((*it)->exited.load()) {
                gone.push_back(*it);
                it = conns_.erase(it);
            } else {
                ++it;
            }
        }
    }
    for (auto& c : gone) {
        if (c->thread.joinable()) c->thread.join();
        ::close(c->fd);
        ::close(c->wake_fd);
        --counters_->active;
    }
}

void ViconServer::conn_loop(std::shared_ptr<Conn> c) {
    auto finish = [&](const std::string& why) {
        if (!why.empty()) log(c->peer + ": " + why);
        c->exited.store(true);
    };
    const int send_ms = static_cast<int>(options_.send_timeout_s * 1000);
    std::vector<std::uint8_t> out;
    encode_object_enums_packet(out);
    if (send_all(c->fd, out.data(), out.size(), send_ms) != Sent::Ok) return finish("could not send ObjectEnums");

    // Requests are tiny: one buffer of the largest allowed request, allocated once.
    std::vector<std::uint8_t> rx(wire::kHeaderBytes + options_.max_request_bytes);
    std::size_t rx_used = 0;
    wire::ClientPacket req;
    std::vector<std::shared_ptr<const Frame>> to_send;
    std::vector<std::vector<std::uint8_t>> control;
    const double connected_at = steady_s();
    double last_activity = connected_at;  // bytes received or frames sent
    double partial_since = 0;             // when the oldest unparsed request byte arrived
    bool requested = false;               // a whole request has come

    while (!stopping_.load()) {
        pollfd pf[2] = {{c->fd, POLLIN, 0}, {c->wake_fd, POLLIN, 0}};
        const int r = ::poll(pf, 2, 200);
        if (r < 0 && errno != EINTR) return finish(std::string("poll: ") + std::strerror(errno));
        if (pf[1].revents & POLLIN) {
            std::uint64_t v = 0;
            [[maybe_unused]] auto rr = ::read(c->wake_fd, &v, sizeof v);
        }
        const double now = steady_s();
        if (pf[0].revents & (POLLIN | POLLHUP | POLLERR)) {
            // Never more than the buffer holds: a whole request always fits (longer ones are
            // rejected from their header).
            const ssize_t n = ::recv(c->fd, rx.data() + rx_used, rx.size() - rx_used, MSG_DONTWAIT);
            if (n == 0) return finish("");  // orderly close by the client
            if (n < 0 && errno != EAGAIN && errno != EINTR) return finish("");
            if (n > 0) {
                if (rx_used == 0) partial_since = now;
                rx_used += static_cast<std::size_t>(n);
                last_activity = now;
            }
            // Parse every whole packet in the buffer.
            std::size_t off = 0;
            bool any = false;
            while (rx_used - off >= wire::kHeaderBytes) {
                std::uint32_t len = 0;
                const auto st = wire::packet_length(rx.data() + off,
                                                    static_cast<std::uint32_t>(options_.max_request_bytes), &len);
                if (!st.ok()) {
                    ++counters_->malformed;
                    return finish("dropped: malformed request: " + st.message());
                }
                if (rx_used - off < wire::kHeaderBytes + len) break;
                const auto ds = wire::decode_client_packet(rx.data() + off, wire::kHeaderBytes + len, req);
                if (!ds.ok()) {
                    ++counters_->malformed;
                    return finish("dropped: malformed request: " + ds.message());
                }
                off += wire::kHeaderBytes + len;
                any = true;
                requested = true;
                std::shared_ptr<const Frame> latest;
                {
                    std::lock_guard lock(mutex_);
                    latest = latest_;
                }
                std::lock_guard lock(c->m);
                if (req.streaming) c->push = *req.streaming;
                counters_->pulls += static_cast<std::uint64_t>(req.pull_requests);
                for (int i = 0; i < req.pull_requests; ++i) {
                    // Answer with a frame newer than the last one sent, else with the next tick.
                    c->pending_pulls = std::min(c->pending_pulls + 1, 1 << 20);
                    if (latest) c->offer(latest, options_.queue_frames, *counters_);
                }
                if (req.next_frame_credit > 0) {
                    counters_->credits += req.next_frame_credit;
                    c->credit = std::min<std::uint64_t>(c->credit + req.next_frame_credit, 1u << 20);
                }
                for (auto id : req.pings) {
                    if (c->control.size() >= 64) break;
                    wire::ServerPacket echo;
                    echo.ping = id;
                    std::vector<std::uint8_t> bytes;
                    wire::encode_server_packet(echo, bytes);
                    c->control.push_back(std::move(bytes));
                }
            }
            if (off > 0) {
                std::memmove(rx.data(), rx.data() + off, rx_used - off);
                rx_used -= off;
                partial_since = now;  // what is left arrived with the last read
            }
            if (any && options_.wait_client && !started_.load()) {
                // The first client has said what it wants: the script starts now, frame 0 for it.
                std::lock_guard lock(mutex_);
                started_.store(true);
                finished_cv_.notify_all();
            }
        }
        if (options_.request_timeout_s > 0 && rx_used > 0 && now - partial_since > options_.request_timeout_s) {
            ++counters_->request_timeouts;
            return finish("dropped: partial request unfinished after " + std::to_string(options_.request_timeout_s) +
                          " s");
        }
        // A client asks for frames as soon as it has the ObjectEnums: a connection that has
        // not within the request timeout is a silent socket holding a slot (max clients).
        if (options_.request_timeout_s > 0 && !requested && rx_used == 0 && now - connected_at > options_.request_timeout_s) {
            ++counters_->request_timeouts;
            return finish("dropped: no request within " + std::to_string(options_.request_timeout_s) + " s of connecting");
        }
        if (options_.idle_timeout_s > 0 && now - last_activity > options_.idle_timeout_s) {
            ++counters_->idle;
            return finish("dropped: idle (nothing sent or asked for " + std::to_string(options_.idle_timeout_s) +
                          " s)");
        }
        {
            std::lock_guard lock(c->m);
            to_send.assign(c->queue.begin(), c->queue.end());
            c->queue.clear();
            c->in_flight = to_send.size();
            control.swap(c->control);
        }
        auto failed = [&](Sent how) {
            if (stopping_.load()) return finish("");
            if (how == Sent::Stalled) {
                ++counters_->stalled;
                // Reset rather than close: a FIN would wait behind the unread data, and the
                // kernel would hold this client's full buffers for minutes.
                const linger abort{1, 0};
                ::setsockopt(c->fd, SOL_SOCKET, SO_LINGER, &abort, sizeof abort);
                return finish("dropped: stalled (took nothing for " + std::to_string(options_.send_timeout_s) + " s)");
            }
            return finish("disconnected while sending");
        };
        for (const auto& bytes : control) {
            const Sent how = send_all(c->fd, bytes.data(), bytes.size(), send_ms);
            if (how != Sent::Ok) return failed(how);
            ++counters_->pings;
        }
        control.clear();
        for (const auto& f : to_send) {
            const Sent how = send_all(c->fd, f->bytes.data(), f->bytes.size(), send_ms);
            if (how != Sent::Ok) return failed(how);
            ++counters_->sent;
        }
        if (!to_send.empty()) {
            last_activity = steady_s();
            std::lock_guard lock(c->m);
            c->in_flight = 0;
        }
        to_send.clear();
    }
    finish("");
}

void ViconServer::schedule_loop() {
    using clock = std::chrono::steady_clock;
    if (options_.wait_client) {
        std::unique_lock lock(mutex_);
        finished_cv_.wait(lock, [this] { return started_.load() || stopping_.load(); });
    }
    started_.store(true);
    const SteadyTime t0 = clock::now();
    std::mt19937_64 rng(options_.seed);
    std::uniform_real_distribution<double> uni(0.0, 1.0);
    const std::int64_t count = script_->frame_count();
    const double pass = script_->pass_s();
    double next_disconnect = options_.disconnect_every_s;
    auto since = [&](SteadyTime t) { return std::chrono::duration<double>(t - t0).count(); };
    for (std::int64_t n = 0; !stopping_.load(); ++n) {
        const std::int64_t p = n / count;
        if (!options_.loop && p >= 1) break;
        // Due times come from t0 and the tick number alone, so errors never accumulate.
        const double due = static_cast<double>(p) * pass + script_->due_s(n % count);
        const double delay = options_.jitter_ms > 0 ? uni(rng) * options_.jitter_ms * 1e-3 : 0.0;
        const auto when = t0 + std::chrono::duration_cast<clock::duration>(std::chrono::duration<double>(due + delay));
        {
            std::unique_lock lock(mutex_);
            finished_cv_.wait_until(lock, when, [this] { return stopping_.load(); });
        }
        if (stopping_.load()) break;
        if (options_.disconnect_every_s > 0 && since(clock::now()) >= next_disconnect) {
            next_disconnect += options_.disconnect_every_s;
            std::lock_guard lock(mutex_);
            for (auto& c : conns_) {
                if (c->exited.load()) continue;
                ::shutdown(c->fd, SHUT_RDWR);
                ++counters_->forced;
            }
            if (!conns_.empty()) log("closing every connection (--disconnect-every)");
        }
        ++counters_->scheduled;
        if (options_.drop_probability > 0 && uni(rng) < options_.drop_probability) {
            ++counters_->dropped;
            continue;
        }
        auto f = std::make_shared<Frame>();
        f->n = n;
        f->bytes.reserve(4096);
        script_->packet(n, f->bytes);
        std::shared_ptr<const Frame> cf = f;
        {
            std::lock_guard lock(mutex_);
            latest_ = cf;
            for (auto& c : conns_) {
                bool queued = false;
                {
                    std::lock_guard cl(c->m);
                    queued = c->offer(cf, options_.queue_frames, *counters_);
                }
                if (queued) c->wake();
            }
        }
        if (options_.on_frame) options_.on_frame(n, due, since(clock::now()));
    }
    {
        std::lock_guard lock(mutex_);
        if (!stopping_.load()) finished_.store(true);
    }
    finished_cv_.notify_all();
}

bool ViconServer::wait(double timeout_s) {
    std::unique_lock lock(mutex_);
    auto done = [this] { return finished_.load() || stopping_.load(); };
    if (timeout_s < 0)
        finished_cv_.wait(lock, done);
    else
        finished_cv_.wait_for(lock, std::chrono::duration<double>(timeout_s), done);
    return finished_.load();
}

bool ViconServer::drain(double timeout_s) {
    const auto until = std::chrono::steady_clock::now() + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                                              std::chrono::duration<double>(std::max(0.0, timeout_s)));
    for (;;) {
        bool left = false;
        {
            std::lock_guard lock(mutex_);
            for (auto& c : conns_) {
                if (c->exited.load()) continue;
                std::lock_guard cl(c->m);
                left = left || !c->queue.empty() || c->in_flight > 0;
            }
        }
        if (!left) return true;
        if (std::chrono::steady_clock::now() >= until) return false;
        std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
}

void ViconServer::stop() {
    {
        std::lock_guard lock(mutex_);
        if (stopping_.exchange(true)) return;
    }
    finished_cv_.notify_all();
    if (stop_pipe_[1] >= 0) {
        const char x = 1;
        [[maybe_unused]] auto r = ::write(stop_pipe_[1], &x, 1);
    }
    if (accept_thread_.joinable()) accept_thread_.join();
    if (schedule_thread_.joinable()) schedule_thread_.join();
    std::vector<std::shared_ptr<Conn>> all;
    {
        std::lock_guard lock(mutex_);
        all.swap(conns_);
    }
    for (auto& c : all) {
        ::shutdown(c->fd, SHUT_RDWR);
        c->wake();
    }
    for (auto& c : all) {
        if (c->thread.joinable()) c->thread.join();
        ::close(c->fd);
        ::close(c->wake_fd);
        --counters_->active;
    }
    if (listen_fd_ >= 0) ::close(listen_fd_);
    listen_fd_ = -1;
    for (int& fd : stop_pipe_) {
        if (fd >= 0) ::close(fd);
        fd = -1;
    }
}

ServerStats ViconServer::stats() const {
    ServerStats s;
    const Counters& k = *counters_;
    s.clients_accepted = k.accepted;
    s.clients_active = k.active;
    s.frames_scheduled = k.scheduled;
    s.frames_dropped = k.dropped;
    s.packets_sent = k.sent;
    s.queue_overflows = k.overflows;
    s.malformed_requests = k.malformed;
    s.forced_disconnects = k.forced;
    s.pings_echoed = k.pings;
    s.pull_requests = k.pulls;
    s.prefetch_credits = k.credits;
    s.clients_refused = k.refused;
    s.idle_timeouts = k.idle;
    s.request_timeouts = k.request_timeouts;
    s.stalled = k.stalled;
    s.accept_errors = k.accept_errors;
    return s;
}

}  // namespace mofrag::capture
