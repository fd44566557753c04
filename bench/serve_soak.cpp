// Soak test of the feed server: a looping take served on 127.0.0.1 to well-behaved clients
// (push, pull, prefetch) while hostile peers never read, send requests a byte at a time,
// send garbage, or connect and close in storms. Prints one JSON object: what the good
// clients received, what the server refused and dropped, and its memory (VmRSS) over time.
//   bench_serve_soak [--seconds N (600)] [--good N (10)] [--hostile N (100)] [--rate HZ (120)]
// Loopback only; everything stops after --seconds.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "capture/vicon_client.h"
#include "capture/vicon_server.h"
#include "capture/vicon_wire.h"
#include "core/take.h"

namespace {

using namespace mofrag;
using clock_type = std::chrono::steady_clock;

long vm_kb(const char* field) {
    std::ifstream in("/proc/self/status");
    std::string line;
    const std::size_t n = std::strlen(field);
    while (std::getline(in, line))
        if (line.compare(0, n, field) == 0) return std::atol(line.c_str() + n + 1);
    return -1;
}

int open_fds() {
    int n = 0;
    std::error_code ec;
    for (auto it = std::filesystem::directory_iterator("/proc/self/fd", ec); !ec && it != std::filesystem::directory_iterator(); ++it) ++n;
    return n;
}

// A face-sized take: 60 markers on slow circles, 1 s long.
Take soak_take(double rate) {
    std::vector<std::string> names;
    for (int i = 0; i < 60; ++i) names.push_back(std::string("M").append(std::to_string(i)));
    Take t;
    t.layout = MarkerLayout::from_names(names);
    t.rate_hz = rate;
    const auto frames = static_cast<std::int64_t>(rate);
    for (std::int64_t k = 0; k < frames; ++k) {
        MarkerFrame f(60);
        f.index = k + 1;
        for (int i = 0; i < 60; ++i) {
            const double a = 2 * M_PI * static_cast<double>(k) / static_cast<double>(frames) + i;
            if ((k + i) % 13 != 0) f.set(i, Eigen::Vector3d(10 * i + 5 * std::cos(a), 5 * std::sin(a), 1000 + i));
        }
        t.frames.push_back(f);
    }
    return t;
}

int connect_loopback(int port, int rcvbuf = 0) {
    const int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
    if (fd < 0) return -1;
    if (rcvbuf > 0) ::setsockopt(fd, SOL_SOCKET, SO_RCVBUF, &rcvbuf, sizeof rcvbuf);
    timeval tv{0, 200000};
    ::setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
    ::setsockopt(fd, SOL_SOCKET, SO_SNDTIMEO, &tv, sizeof tv);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(static_cast<std::uint16_t>(port));
    inet_pton(AF_INET, "127.0.0.1", &a.sin_addr);
    if (::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
        ::close(fd);
        return -1;
    }
    return fd;
}

// True once the peer closed (recv 0 or an error), within the socket's receive timeout.
bool peer_closed(int fd) {
    char buf[4096];
    const ssize_t n = ::recv(fd, buf, sizeof buf, 0);
    return n == 0 || (n < 0 && errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR);
}

enum class Hostile { NeverReads, Slowloris, Garbage, Storm };
const char* hostile_name(Hostile h) {
    switch (h) {
        case Hostile::NeverReads: return "never_reads";
        case Hostile::Slowloris: return "slowloris";
        case Hostile::Garbage: return "garbage";
        case Hostile::Storm: return "storm";
    }
    return "?";
}

struct HostileCounts {
    std::atomic<std::uint64_t> connects{0}, failed_connects{0}, closed_by_server{0};
};

void hostile_loop(Hostile kind, int port, const std::atomic<bool>& stop, HostileCounts& k, unsigned seed) {
    std::mt19937 rng(seed);
    capture::wire::ClientPacket req;
    req.streaming = true;
    std::vector<std::uint8_t> push;
    capture::wire::encode_client_packet(req, push);
    auto nap = [&](int ms) {
        for (int t = 0; t < ms && !stop.load(); t += 20) std::this_thread::sleep_for(std::chrono::milliseconds(20));
    };
    while (!stop.load()) {
        const int fd = connect_loopback(port, kind == Hostile::NeverReads ? 2048 : 0);
        if (fd < 0) {
            ++k.failed_connects;
            nap(100);
            continue;
        }
        ++k.connects;
        switch (kind) {
            case Hostile::NeverReads: {
                ::send(fd, push.data(), push.size(), MSG_NOSIGNAL);
                // Never read; only watch for the server giving up (its FIN shows as POLLRDHUP
                // even with unread data queued), then come back for more.
                while (!stop.load()) {
                    pollfd pf{fd, POLLRDHUP, 0};
                    if (::poll(&pf, 1, 200) > 0 && (pf.revents & (POLLRDHUP | POLLHUP | POLLERR))) break;
                }
                ++k.closed_by_server;
                break;
            }
            case Hostile::Slowloris: {
                // A request announcing 40 bytes, sent one byte a second.
                const std::uint8_t part[] = {0x01, 0x00, 0x2B, 0x1A, 40, 0, 0, 0, 0x12, 0x86, 0x01, 0x00, 1, 0, 0, 0};
                for (std::size_t i = 0; i < sizeof part && !stop.load(); ++i) {
                    if (::send(fd, part + i, 1, MSG_NOSIGNAL) != 1) break;
                    nap(1000);
                    char buf[4096];
                    const ssize_t n = ::recv(fd, buf, sizeof buf, MSG_DONTWAIT);
                    if (n == 0) break;
                }
                while (!stop.load() && !peer_closed(fd)) {
                }
                ++k.closed_by_server;
                break;
            }
            case Hostile::Garbage: {
                std::vector<std::uint8_t> junk(16 + rng() % 2000);
                for (auto& b : junk) b = static_cast<std::uint8_t>(rng());
                if (rng() % 2) std::memcpy(junk.data(), push.data(), 4);  // a valid tag, then nonsense
                ::send(fd, junk.data(), junk.size(), MSG_NOSIGNAL);
                for (int i = 0; i < 50 && !stop.load(); ++i)
                    if (peer_closed(fd)) {
                        ++k.closed_by_server;
                        break;
                    }
                nap(50);
                break;
            }
            case Hostile::Storm: break;  // connect, close, again
        }
        ::close(fd);
        if (kind == Hostile::Storm) std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
}

}  // namespace

int main(int argc, char** argv) {
    double seconds = 600, rate = 120;
    int good = 10, hostile = 100;
    for (int i = 1; i < argc; ++i) {
        const std::string a = argv[i];
        auto value = [&]() -> double {
            if (i + 1 >= argc) {
                std::fprintf(stderr, "bench_serve_soak: %s needs a value\n", a.c_str());
                std::exit(2);
            }
            return std::atof(argv[++i]);
        };
        if (a == "--seconds") seconds = value();
        else if (a == "--good") good = static_cast<int>(value());
        else if (a == "--hostile") hostile = static_cast<int>(value());
        else if (a == "--rate") rate = value();
        else {
            std::fprintf(stderr, "usage: bench_serve_soak [--seconds N] [--good N] [--hostile N] [--rate HZ]\n");
            return 2;
        }
    }
    if (!(seconds > 0) || good < 1 || hostile < 0 || !(rate > 0)) {
        std::fprintf(stderr, "bench_serve_soak: bad arguments\n");
        return 2;
    }

    capture::ServerOptions so;
    so.host = "127.0.0.1";
    so.port = 0;
    so.loop = true;
    std::atomic<std::uint64_t> log_lines{0};
    so.log = [&](const std::string&) { ++log_lines; };
    capture::ViconServer server(capture::take_script(soak_take(rate), "Soak"), so);
    server.start();
    const int port = server.port();

    // Good clients first, so they hold their places under the client cap.
    std::vector<std::unique_ptr<capture::ViconClient>> clients;
    const capture::StreamMode modes[] = {capture::StreamMode::ServerPush, capture::StreamMode::ClientPull,
                                         capture::StreamMode::ClientPullPreFetch};
    for (int i = 0; i < good; ++i) {
        capture::ClientOptions co;
        co.port = port;
        co.mode = modes[i % 3];
        co.next_timeout_s = 0.2;
        co.log = [](const std::string&) {};
        clients.push_back(std::make_unique<capture::ViconClient>(co));
        clients.back()->start();
    }
    for (auto& c : clients) c->wait_ready(5);
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
    const long rss_start = vm_kb("VmRSS:");
    const int fds_start = open_fds();

    std::atomic<bool> stop{false};
    std::unique_ptr<std::atomic<std::uint64_t>[]> frames(new std::atomic<std::uint64_t>[clients.size()]);
    for (std::size_t i = 0; i < clients.size(); ++i) frames[i] = 0;
    std::vector<std::thread> readers;
    for (std::size_t i = 0; i < clients.size(); ++i)
        readers.emplace_back([&, i] {
            while (!stop.load())
                if (clients[i]->next()) ++frames[i];
        });
    HostileCounts counts[4];
    std::vector<std::thread> bad;
    for (int i = 0; i < hostile; ++i) {
        const auto kind = static_cast<Hostile>(i % 4);
        bad.emplace_back([&, kind, i] { hostile_loop(kind, port, stop, counts[i % 4], 1234u + static_cast<unsigned>(i)); });
    }

    // Rates count from here: frames the clients queued before their readers ran are left out.
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
    const auto t0 = clock_type::now();
    std::vector<std::uint64_t> frames_base(clients.size());
    for (std::size_t i = 0; i < clients.size(); ++i) frames_base[i] = frames[i].load();
    long rss_max = rss_start;
    nlohmann::json samples = nlohmann::json::array();
    double next_sample = 0;
    for (;;) {
        const double t = std::chrono::duration<double>(clock_type::now() - t0).count();
        if (t >= seconds) break;
        if (t >= next_sample) {
            const long rss = vm_kb("VmRSS:");
            rss_max = std::max(rss_max, rss);
            samples.push_back({{"t_s", std::round(t)}, {"rss_kb", rss}, {"clients_active", server.stats().clients_active}});
            next_sample += std::max(1.0, seconds / 20);
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(200));
    }
    const double elapsed = std::chrono::duration<double>(clock_type::now() - t0).count();
    std::vector<std::uint64_t> frames_in_run(clients.size());
    for (std::size_t i = 0; i < clients.size(); ++i) frames_in_run[i] = frames[i].load() - frames_base[i];
    stop.store(true);
    for (auto& t : bad) t.join();
    std::this_thread::sleep_for(std::chrono::milliseconds(1000));  // the server notices they left
    const long rss_after_hostile = vm_kb("VmRSS:");
    for (auto& t : readers) t.join();
    nlohmann::json per = nlohmann::json::array();
    std::uint64_t total = 0, dropped = 0, reconnects = 0;
    double min_rate = 1e300;
    for (std::size_t i = 0; i < clients.size(); ++i) {
        const auto s = clients[i]->stats();
        const double r = static_cast<double>(frames_in_run[i]) / elapsed;
        min_rate = std::min(min_rate, r);
        total += frames_in_run[i];
        dropped += s.dropped;
        reconnects += s.connects > 0 ? s.connects - 1 : 0;
        per.push_back({{"mode", capture::mode_name(modes[i % 3])}, {"frames", frames_in_run[i]}, {"dropped", s.dropped},
                       {"rate_hz", r}, {"connects", s.connects}, {"queue_overflows", s.queue_overflows}});
    }
    for (auto& c : clients) c->stop();
    const auto ss = server.stats();
    const int fds_end = open_fds();
    server.stop();

    nlohmann::json hj = nlohmann::json::object();
    for (int k = 0; k < 4; ++k)
        hj[hostile_name(static_cast<Hostile>(k))] = {{"connects", counts[k].connects.load()},
                                                     {"failed_connects", counts[k].failed_connects.load()},
                                                     {"closed_by_server", counts[k].closed_by_server.load()}};
    nlohmann::json j = {
        {"seconds", elapsed},
        {"rate_hz", rate},
        {"good", {{"clients", good},
                  {"frames", total},
                  {"dropped", dropped},
                  {"reconnects", reconnects},
                  {"min_rate_hz", min_rate},
                  {"mean_rate_hz", static_cast<double>(total) / elapsed / good},
                  {"per_client", per}}},
        {"hostile", {{"peers", hostile}, {"by_kind", hj}}},
        {"server", {{"clients_accepted", ss.clients_accepted},
                    {"clients_refused", ss.clients_refused},
                    {"idle_timeouts", ss.idle_timeouts},
                    {"request_timeouts", ss.request_timeouts},
                    {"stalled", ss.stalled},
                    {"malformed_requests", ss.malformed_requests},
                    {"accept_errors", ss.accept_errors},
                    {"queue_overflows", ss.queue_overflows},
                    {"frames_scheduled", ss.frames_scheduled},
                    {"packets_sent", ss.packets_sent},
                    {"log_lines", log_lines.load()}}},
        {"rss_kb", {{"start", rss_start}, {"max_sampled", rss_max}, {"end", rss_after_hostile},
                    {"peak_hwm", vm_kb("VmHWM:")}, {"samples", samples}}},
        {"fds", {{"start", fds_start}, {"end", fds_end}}},
        {"note", "one process: RSS covers the server and the clients"}};
    std::cout << j.dump() << '\n';
    return 0;
}
