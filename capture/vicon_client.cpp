#include "capture/vicon_client.h"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netdb.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cctype>
#include <cstring>
#include <unordered_map>

#include "capture/session_log.h"
#include "capture/vicon_wire.h"
#include "core/error.h"

namespace mofrag::capture {

const char* mode_name(StreamMode m) {
    switch (m) {
        case StreamMode::ServerPush: return "push";
        case StreamMode::ClientPull: return "pull";
        case StreamMode::ClientPullPreFetch: return "prefetch";
    }
    return "push";
}

std::optional<StreamMode> mode_from_name(const std::string& name) {
    if (name == "push") return StreamMode::ServerPush;
    if (name == "pull") return StreamMode::ClientPull;
    if (name == "prefetch") return StreamMode::ClientPullPreFetch;
    return std::nullopt;
}

std::pair<std::string, int> parse_feed_address(const std::string& feed) {
    std::string host = feed;
    int port = 801;
    const auto colon = feed.rfind(':');
    if (colon != std::string::npos) {
        host = feed.substr(0, colon);
        const std::string p = feed.substr(colon + 1);
        char* end = nullptr;
        const long v = std::strtol(p.c_str(), &end, 10);
        if (p.empty() || *end != '\0' || v < 1 || v > 65535)
            throw UsageError("bad port in feed address '" + feed + "' (expected HOST[:PORT], port 1..65535)");
        port = static_cast<int>(v);
    }
    if (host.empty()) throw UsageError("empty host in feed address '" + feed + "'");
    return {host, port};
}

bool ClientOptions::valid(std::string* why) const {
    auto bad = [why](const char* m) {
        if (why) *why = m;
        return false;
    };
    if (host.empty()) return bad("host must not be empty");
    if (port < 1 || port > 65535) return bad("port must be in 1..65535");
    if (pipeline < 1 || pipeline > 64) return bad("pipeline must be in 1..64");
    if (!(backoff_initial_s > 0) || !(backoff_max_s >= backoff_initial_s)) return bad("bad back-off times");
    if (!(connect_timeout_s > 0) || !(next_timeout_s >= 0)) return bad("bad timeouts");
    if (queue_frames < 1) return bad("queue bound must be ≥ 1 frame");
    if (max_packet_bytes < 1024) return bad("max packet size must be ≥ 1024 bytes");
    if (!(ping_every_s >= 0)) return bad("ping interval must be ≥ 0");
    return true;
}

namespace {

// Why a connect failed, in the words a user reads ("connection refused", "timed out").
std::string connect_reason(int err) {
    switch (err) {
        case ECONNREFUSED: return "connection refused";
        case ETIMEDOUT: return "timed out";
        case EHOSTUNREACH: return "host unreachable";
        case ENETUNREACH: return "network unreachable";
        default: break;
    }
    std::string s = std::strerror(err);
    if (!s.empty()) s[0] = static_cast<char>(std::tolower(static_cast<unsigned char>(s[0])));
    return s;
}

// Connects with a timeout; returns the socket or -1 (reason in *why; *unknown_host when the
// name does not resolve, which retrying does not mend; *refused when the host answered that
// nothing listens on the port).
int connect_to(const std::string& host, int port, double timeout_s, std::string* why, bool* unknown_host,
               bool* refused) {
    addrinfo hints{}, *res = nullptr;
    hints.ai_family = AF_INET;  // IPv4 only, as the SDK
    hints.ai_socktype = SOCK_STREAM;
    const std::string service = std::to_string(port);
    const int gai = getaddrinfo(host.c_str(), service.c_str(), &hints, &res);
    if (gai != 0 || !res) {
        *unknown_host = gai == EAI_NONAME || gai == EAI_FAIL
#ifdef EAI_NODATA
                        || gai == EAI_NODATA
#endif
#ifdef EAI_ADDRFAMILY
                        || gai == EAI_ADDRFAMILY
#endif
            ;
        *why = *unknown_host ? std::string("unknown host") : std::string("cannot resolve: ") + gai_strerror(gai);
        if (res) freeaddrinfo(res);
        return -1;
    }
    const int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC | SOCK_NONBLOCK, 0);
    if (fd < 0) {
        freeaddrinfo(res);
        *why = std::string("socket: ") + std::strerror(errno);
        return -1;
    }
    int r = ::connect(fd, res->ai_addr, res->ai_addrlen);
    freeaddrinfo(res);
    if (r != 0 && errno != EINPROGRESS) {
        *refused = errno == ECONNREFUSED;
        *why = connect_reason(errno);
        ::close(fd);
        return -1;
    }
    if (r != 0) {
        pollfd pf{fd, POLLOUT, 0};
        r = ::poll(&pf, 1, static_cast<int>(timeout_s * 1000));
        int err = 0;
        socklen_t len = sizeof err;
        ::getsockopt(fd, SOL_SOCKET, SO_ERROR, &err, &len);
        if (r <= 0 || err != 0) {
            *refused = r > 0 && err == ECONNREFUSED;
            *why = r <= 0 ? std::string("timed out") : connect_reason(err);
            ::close(fd);
            return -1;
        }
    }
    int one = 1;
    ::setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
    int rcv = 4 << 20;
    ::setsockopt(fd, SOL_SOCKET, SO_RCVBUF, &rcv, sizeof rcv);
    return fd;
}

bool send_all(int fd, const std::vector<std::uint8_t>& b) {
    const std::uint8_t* p = b.data();
    std::size_t n = b.size();
    while (n > 0) {
        const ssize_t w = ::send(fd, p, n, MSG_NOSIGNAL);
        if (w < 0 && (errno == EINTR || errno == EAGAIN || errno == EWOULDBLOCK)) {
            pollfd pf{fd, POLLOUT, 0};
            if (::poll(&pf, 1, 5000) <= 0) return false;
            continue;
        }
        if (w <= 0) return false;
        p += w;
        n -= static_cast<std::size_t>(w);
    }
    return true;
}

// Types a marker client asks for (what the SDK wants after Connect plus marker data).
const std::vector<std::uint32_t>& wanted_types() {
    namespace t = wire::type;
    static const std::vector<std::uint32_t> v = {
        t::StreamInfo, t::SubjectInfo,   t::FrameInfo,     t::LabeledRecons,   t::UnlabeledRecons,
        t::Timecode,   t::LatencyInfo,   t::SubjectHealth, t::ApplicationInfo, t::FrameRateInfo,
        t::ObjectQuality, t::Contents};
    return v;
}

}  // namespace

ViconClient::ViconClient(ClientOptions options)
    : options_(std::move(options)), clock_(options_.clock ? options_.clock : &own_clock_) {}

ViconClient::~ViconClient() {
    stop();
    for (int& fd : wake_pipe_)
        if (fd >= 0) ::close(fd);
}

void ViconClient::start() {
    std::string why;
    if (!options_.valid(&why)) throw UsageError(why);
    if (::pipe2(wake_pipe_, O_CLOEXEC | O_NONBLOCK) != 0) throw Error("pipe failed");
    thread_ = std::thread([this] { run(); });
}

void ViconClient::stop() {
    if (stopping_.exchange(true)) return;
    if (wake_pipe_[1] >= 0) {
        const char x = 1;
        [[maybe_unused]] auto r = ::write(wake_pipe_[1], &x, 1);
    }
    if (thread_.joinable()) thread_.join();
    ended_.store(true);
    cv_.notify_all();
}

void ViconClient::log(const std::string& line) {
    if (options_.log) {
        options_.log(line);
        return;
    }
    const double now = own_clock_.now_s();
    if (now - log_window_s_ >= 1.0) {
        log_window_s_ = now;
        log_in_window_ = 0;
    }
    if (++log_in_window_ <= 10) std::fprintf(stderr, "mofrag: feed: %s\n", line.c_str());
}

void ViconClient::run() {
    double backoff = options_.backoff_initial_s;
    const std::string where = options_.host + ":" + std::to_string(options_.port);
    bool ever = false;
    bool answered = false;       // a server has sent its first packet
    bool closed_logged = false;  // "closed before answering" said for this outage
    const double t_start = own_clock_.now_s();
    const bool can_give_up = options_.feed_timeout_s > 0;
    auto fail = [&](const std::string& why) {
        std::lock_guard lock(mutex_);
        failure_ = where + ": " + why;
    };
    // Before any server has answered, the feed timeout bounds the whole wait.
    auto timed_out = [&] { return can_give_up && !answered && own_clock_.now_s() - t_start >= options_.feed_timeout_s; };
    // Waits `s` (interruptible by stop()), never past the feed timeout.
    auto pause = [&](double s) {
        if (can_give_up && !answered) s = std::min(s, std::max(0.0, t_start + options_.feed_timeout_s - own_clock_.now_s()));
        pollfd pf{wake_pipe_[0], POLLIN, 0};
        ::poll(&pf, 1, static_cast<int>(s * 1000));
    };
    while (!stopping_.load()) {
        std::string why;
        bool unknown_host = false, refused = false;
        {
            std::lock_guard lock(mutex_);
            ++stats_.connect_attempts;
        }
        const int fd = connect_to(options_.host, options_.port, options_.connect_timeout_s, &why, &unknown_host, &refused);
        if (fd < 0) {
            // A refused first connect is the host's answer that nothing listens there (it comes
            // in microseconds): waiting out the feed timeout would not change it. Once a server
            // has been reached, a refusal is a restart in progress and is retried.
            const bool refused_first = refused && !ever;
            if (!options_.reconnect || (can_give_up && !answered && (unknown_host || refused_first)) || timed_out()) {
                if (!options_.reconnect) log(where + ": " + why);
                fail(why);
                break;
            }
            pause(backoff);
            backoff = std::min(backoff * 2, options_.backoff_max_s);
            continue;
        }
        {
            std::lock_guard lock(mutex_);
            ++stats_.connects;
        }
        if (ever) reconnected_ = true;
        ever = true;
        connected_.store(true);
        if (options_.session_log)
            options_.session_log->append(LogRecordKind::Connected, clock_->now_s(),
                                         reinterpret_cast<const std::uint8_t*>(where.data()), where.size());
        // A server that accepts but never answers counts against the feed timeout too.
        bool silent = false;
        const bool answer = session(fd, can_give_up && !answered ? t_start + options_.feed_timeout_s : -1.0, &silent);
        ::close(fd);
        connected_.store(false);
        {
            std::lock_guard lock(mutex_);
            ++stats_.disconnects;
        }
        if (options_.session_log) options_.session_log->append(LogRecordKind::Disconnected, clock_->now_s(), nullptr, 0);
        if (stopping_.load()) break;
        const std::string closed = "the server closed the connection before sending anything (full? see its --max-clients)";
        if (silent) {
            fail("timed out (connected, but the server sent nothing)");
            break;
        }
        if (answer) {
            answered = true;
            closed_logged = false;
            backoff = options_.backoff_initial_s;
        } else if (!options_.reconnect || timed_out()) {
            fail(closed);
            break;
        } else {
            // A server that closes at once (full) is asked again later and later, and said once.
            if (!closed_logged) log(where + ": " + closed + "; retrying, less and less often");
            closed_logged = true;
        }
        if (!options_.reconnect) break;
        pause(backoff);
        if (!answer) backoff = std::min(backoff * 2, options_.backoff_max_s);
    }
    ended_.store(true);
    cv_.notify_all();
}

bool ViconClient::session(int fd, double answer_by_s, bool* silent) {
    std::vector<std::uint8_t> rx(1 << 16);
    std::size_t used = 0;
    bool negotiated = false;
    wire::ServerPacket packet;
    wire::ClientPacket out_req;
    std::vector<std::uint8_t> out;
    MarkerFrame frame;
    std::unordered_map<std::uint64_t, double> pings_sent;
    std::uint64_t ping_id = 0;
    double last_ping = -1e9;
    const std::string where = options_.host + ":" + std::to_string(options_.port);

    auto send_request = [&](int pulls, std::uint64_t credit, std::optional<bool> streaming,
                            bool with_enums) -> bool {
        out_req.clear();
        if (with_enums) {
            out_req.has_object_enums = true;
            for (auto t : wanted_types())
                if (std::binary_search(packet.object_enums.begin(), packet.object_enums.end(), t) ||
                    std::find(packet.object_enums.begin(), packet.object_enums.end(), t) != packet.object_enums.end())
                    out_req.object_enums.push_back(t);
        }
        out_req.pull_requests = pulls;
        out_req.next_frame_credit = credit;
        out_req.streaming = streaming;
        const double now = clock_->now_s();
        if (options_.ping_every_s > 0 && now - last_ping >= options_.ping_every_s && pings_sent.size() < 64) {
            last_ping = now;
            out_req.pings.push_back(++ping_id);
            pings_sent[ping_id] = now;
        }
        if (!with_enums && pulls == 0 && credit == 0 && !streaming && out_req.pings.empty()) return true;
        out.clear();
        wire::encode_client_packet(out_req, out);
        return send_all(fd, out);
    };

    while (!stopping_.load()) {
        pollfd pf[2] = {{fd, POLLIN, 0}, {wake_pipe_[0], POLLIN, 0}};
        const int r = ::poll(pf, 2, 200);
        if (r < 0 && errno != EINTR) return negotiated;
        if (pf[1].revents) return negotiated;
        if (r == 0) {
            if (!negotiated && answer_by_s >= 0 && own_clock_.now_s() >= answer_by_s) {
                if (silent) *silent = true;
                return false;
            }
            if (negotiated && options_.mode == StreamMode::ServerPush && !send_request(0, 0, std::nullopt, false))
                return negotiated;
            continue;
        }
        if (used == rx.size()) rx.resize(rx.size() * 2);
        const ssize_t n = ::recv(fd, rx.data() + used, rx.size() - used, 0);
        if (n == 0) {
            if (negotiated) log(where + ": connection closed by the server");  // else run() says it, once
            return negotiated;
        }
        if (n < 0) {
            if (errno == EINTR || errno == EAGAIN) continue;
            log(where + ": " + std::strerror(errno));
            return negotiated;
        }
        used += static_cast<std::size_t>(n);
        std::size_t off = 0;
        while (used - off >= wire::kHeaderBytes) {
            std::uint32_t len = 0;
            const auto st = wire::packet_length(rx.data() + off, options_.max_packet_bytes, &len);
            if (!st.ok()) {
                std::lock_guard lock(mutex_);
                ++stats_.malformed;
                log(where + ": dropping the connection: " + st.message());
                return negotiated;
            }
            const std::size_t whole = wire::kHeaderBytes + len;
            if (used - off < whole) {
                if (rx.size() < whole) rx.resize(whole);
                break;
            }
            const double t = clock_->now_s();
            const std::uint8_t* p = rx.data() + off;
            off += whole;
            if (options_.session_log) options_.session_log->append(LogRecordKind::Packet, t, p, whole);
            const auto ds = wire::decode_server_packet(p, whole, packet);
            {
                std::lock_guard lock(mutex_);
                ++stats_.packets;
                stats_.bytes += whole;
                if (!ds.ok()) ++stats_.malformed;
                else stats_.malformed_samples += static_cast<std::uint64_t>(packet.nonfinite_samples);
            }
            if (!ds.ok()) {
                log(where + ": dropping the connection: malformed packet: " + ds.message());
                return negotiated;
            }
            if (packet.nonfinite_samples > 0 && t - nonfinite_logged_s_ >= 5.0) {
                nonfinite_logged_s_ = t;  // one line per 5 s, however many come
                std::uint64_t total = 0;
                {
                    std::lock_guard lock(mutex_);
                    total = stats_.malformed_samples;
                }
                log(where + ": NaN / infinite marker samples left out (occluded), " + std::to_string(total) + " so far");
            }
            if (!negotiated) {
                if (!packet.has_object_enums) {
                    log(where + ": the server's first packet has no ObjectEnums");
                    return negotiated;
                }
                std::sort(packet.object_enums.begin(), packet.object_enums.end());
                negotiated = true;
                bool ok = true;
                switch (options_.mode) {
                    case StreamMode::ServerPush: ok = send_request(0, 0, true, true); break;
                    case StreamMode::ClientPull: ok = send_request(options_.pipeline, 0, false, true); break;
                    case StreamMode::ClientPullPreFetch:
                        ok = send_request(0, static_cast<std::uint64_t>(options_.pipeline), std::nullopt, true);
                        break;
                }
                if (!ok) return negotiated;
                continue;
            }
            if (packet.ping) {
                auto it = pings_sent.find(*packet.ping);
                if (it != pings_sent.end()) {
                    std::lock_guard lock(mutex_);
                    stats_.ping_rtt_ms = (t - it->second) * 1e3;
                    pings_sent.erase(it);
                }
            }
            if (!assembler_.assemble(packet, t, frame)) continue;
            accept_frame(frame);
            bool ok = true;
            if (options_.mode == StreamMode::ClientPull)
                ok = send_request(1, 0, std::nullopt, false);
            else if (options_.mode == StreamMode::ClientPullPreFetch)
                ok = send_request(0, 1, std::nullopt, false);
            if (!ok) return negotiated;
        }
        if (off > 0) {
            std::memmove(rx.data(), rx.data() + off, used - off);
            used -= off;
        }
    }
    return negotiated;
}

void ViconClient::accept_frame(MarkerFrame& frame) {
    std::lock_guard lock(mutex_);
    rate_ = assembler_.rate_hz();
    if (assembler_.layout().size() != shared_layout_.size()) shared_layout_ = assembler_.layout();
    const std::int64_t idx = frame.index;
    bool restart = false;
    if (last_index_ >= 0) {
        if (reconnected_) stats_.outage_s += std::max(0.0, frame.receive_time_s - last_receive_s_);
        if (idx == last_index_) {
            ++stats_.duplicates;
            reconnected_ = false;
            return;
        }
        if (idx < last_index_) {
            if (!reconnected_) {
                ++stats_.out_of_order;
                return;
            }
            // A restarted source numbers from the start again: a new segment, every frame kept.
            restart = true;
            ++stats_.restarts;
            log("frame numbers restarted after a reconnect (" + std::to_string(last_index_) + " → " +
                std::to_string(idx) + "): new segment");
        } else if (idx > last_index_ + 1) {
            stats_.dropped += static_cast<std::uint64_t>(idx - last_index_ - 1);
            gaps_.push_back(FrameGap{last_index_, idx, reconnected_});
            if (reconnected_) ++stats_.gaps;
        }
    }
    reconnected_ = false;
    last_index_ = idx;
    last_receive_s_ = frame.receive_time_s;
    ++stats_.frames;
    if (static_cast<int>(queue_.size()) >= options_.queue_frames) {
        const bool lost_restart = queue_.front().restart;
        queue_.pop_front();
        if (lost_restart && !queue_.empty()) queue_.front().restart = true;  // the boundary stays
        else if (lost_restart) restart = true;
        ++stats_.queue_overflows;
    }
    queue_.push_back(Queued{frame, restart});
    ready_.store(true);
    cv_.notify_all();
}

bool ViconClient::wait_ready(double timeout_s) {
    std::unique_lock lock(mutex_);
    cv_.wait_for(lock, std::chrono::duration<double>(timeout_s), [this] { return ready_.load() || ended_.load(); });
    return ready_.load();
}

double ViconClient::rate_hz() const {
    std::lock_guard lock(mutex_);
    return rate_;
}

std::optional<MarkerFrame> ViconClient::next() {
    std::unique_lock lock(mutex_);
    cv_.wait_for(lock, std::chrono::duration<double>(options_.next_timeout_s),
                 [this] { return !queue_.empty() || ended_.load(); });
    if (queue_.empty()) return std::nullopt;
    MarkerFrame f = std::move(queue_.front().frame);
    restarted_ = queue_.front().restart;
    queue_.pop_front();
    if (layout_.size() != shared_layout_.size()) layout_ = shared_layout_;
    return f;
}

bool ViconClient::finished() const {
    std::lock_guard lock(mutex_);
    return ended_.load() && queue_.empty();
}

ClientStats ViconClient::stats() const {
    std::lock_guard lock(mutex_);
    return stats_;
}

std::string ViconClient::failure() const {
    std::lock_guard lock(mutex_);
    return failure_;
}

std::vector<FrameGap> ViconClient::gaps() const {
    std::lock_guard lock(mutex_);
    return gaps_;
}

}  // namespace mofrag::capture
