// Encode + send latency of the puppet outputs per frame (Live Link Face packet and an OSC
// bundle to receivers on 127.0.0.1 that drain their sockets), the cost a live solver's sink
// adds to the frame loop. Prints one JSON row per output: p50, p99, max (ms) over the frames,
// and how many datagrams the receiver got. --frames N (default 20000), --gate: exit 1 when a
// p99 is 2 ms or more.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>

#include "stream/play.h"
#include "stream/udp_out.h"

using namespace mofrag;

namespace {

// A receiver that counts datagrams until stopped.
struct Drain {
    int fd = -1, port = 0;
    std::atomic<bool> stop{false};
    std::atomic<long long> got{0};
    std::thread thread;
    Drain() {
        fd = ::socket(AF_INET, SOCK_DGRAM, 0);
        sockaddr_in a{};
        a.sin_family = AF_INET;
        a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
        ::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a);
        socklen_t len = sizeof a;
        ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len);
        port = ntohs(a.sin_port);
        int big = 8 << 20;
        ::setsockopt(fd, SOL_SOCKET, SO_RCVBUF, &big, sizeof big);
        thread = std::thread([this] {
            char buf[65536];
            while (!stop.load()) {
                pollfd p{fd, POLLIN, 0};
                if (::poll(&p, 1, 50) > 0)
                    while (::recv(fd, buf, sizeof buf, MSG_DONTWAIT) > 0) ++got;
            }
        });
    }
    ~Drain() {
        stop = true;
        thread.join();
        ::close(fd);
    }
};

}  // namespace

int main(int argc, char** argv) {
    long long frames = 20000;
    bool gate = false;
    for (int i = 1; i < argc; ++i) {
        if (!std::strcmp(argv[i], "--frames") && i + 1 < argc) frames = std::atoll(argv[++i]);
        else if (!std::strcmp(argv[i], "--gate")) gate = true;
    }
    bool ok = true;
    for (const char* kind : {"live-link", "osc-bundle", "osc-messages", "live-link+osc-bundle"}) {
        Drain a, b;
        std::vector<std::unique_ptr<stream::FaceOutput>> outs;
        const std::string k = kind;
        stream::LiveLinkIdentity id;
        id.device_id = stream::random_device_id();
        if (k.rfind("live-link", 0) == 0) outs.push_back(std::make_unique<stream::LiveLinkSender>(stream::Endpoint{"127.0.0.1", static_cast<std::uint16_t>(a.port)}, id));
        if (k.find("osc") != std::string::npos)
            outs.push_back(std::make_unique<stream::OscSender>(stream::Endpoint{"127.0.0.1", static_cast<std::uint16_t>(b.port)}, k.find("messages") == std::string::npos));
        stream::LatencyHistogram h;
        FaceWeights w;
        for (long long f = 0; f < frames; ++f) {
            w.frame = f;
            w.time_s = static_cast<double>(f) / 60;
            for (int s = 0; s < kArkitShapeCount; ++s) w.shapes[static_cast<size_t>(s)] = static_cast<float>(0.5 + 0.5 * std::sin(0.01 * static_cast<double>(f) + s));
            w.head_ypr_rad = {0.1 * std::sin(0.02 * static_cast<double>(f)), 0.05, -0.02};
            const auto t0 = std::chrono::steady_clock::now();
            for (auto& o : outs) o->send(w);
            h.add(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
            // Paced at about 1 kHz: a receiver can keep up, as an engine reading 60 Hz would.
            if (f % 16 == 15) std::this_thread::sleep_for(std::chrono::milliseconds(16));
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(300));
        long long datagrams = 0, errors = 0;
        for (auto& o : outs) datagrams += o->stats().datagrams, errors += o->stats().errors;
        const auto s = h.summary();
        std::printf("%s\n", nlohmann::json{{"output", kind},
                                           {"frames", s.frames},
                                           {"p50_ms", s.p50_ms},
                                           {"p99_ms", s.p99_ms},
                                           {"max_ms", s.max_ms},
                                           {"datagrams_sent", datagrams},
                                           {"send_errors", errors},
                                           {"datagrams_received", a.got.load() + b.got.load()}}
                                .dump()
                                .c_str());
        if (s.p99_ms >= 2.0) ok = false;
    }
    return gate && !ok ? 1 : 0;
}
