// Feed benchmark (prints one JSON object):
// - server: a forked `ViconServer` process streaming 120 Hz × 73 markers to 10 push clients;
//   its CPU (getrusage, % of one core) and send jitter (hand-out time − due time, p50/p99);
// - end-to-end latency on loopback: client receive time − frame due time (same monotonic clock
//   across processes), p50/p99, over all 10 clients;
// - client decode time per frame (decode_server_packet + FrameAssembler::assemble).
// Usage: bench_feed [seconds=10] [clients=10] [markers=73] [rate=120]
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <mutex>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#include <vector>

#include "capture/vicon_client.h"
#include "capture/vicon_frames.h"
#include "capture/vicon_server.h"
#include "capture/vicon_wire.h"

using namespace mofrag;
using namespace mofrag::capture;

namespace {

double mono_s() {
    return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

class MonoClock final : public Clock {
public:
    double now_s() const override { return mono_s(); }
};

double pct(std::vector<double> v, double q) {
    if (v.empty()) return 0;
    const auto k = static_cast<std::size_t>(q * static_cast<double>(v.size() - 1));
    std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
    return v[k];
}

Take face_take(int markers, std::int64_t frames, double rate) {
    std::vector<std::string> names;
    for (int i = 0; i < markers; ++i) names.push_back("Face_" + std::to_string(i));
    Take t;
    t.layout = MarkerLayout::from_names(names);
    t.rate_hz = rate;
    Timecode tc;
    tc.hours = 10;
    tc.standard = TimecodeStandard::NTSC;
    tc.subframes_per_frame = 4;
    t.start_timecode = tc;
    for (std::int64_t k = 0; k < frames; ++k) {
        MarkerFrame f(markers);
        f.index = k + 1;
        for (int i = 0; i < markers; ++i)
            if ((k * 7 + i) % 50 != 0)
                f.set(i, Eigen::Vector3d(i * 10.0 + std::sin(k * 0.01), 200 + std::cos(k * 0.02 + i), 1500 + k * 0.001));
        t.frames.push_back(f);
    }
    return t;
}

double decode_us_per_frame(int markers) {
    Take take = face_take(markers, 1, 120);
    TakeFrameEncoder enc(take, "Face", 120);
    std::vector<std::uint8_t> bytes;
    enc.encode(0, bytes);
    wire::ServerPacket p;
    FrameAssembler a;
    MarkerFrame f;
    const int iters = 200000;
    for (int i = 0; i < 1000; ++i) {  // warm-up: sizes the buffers
        wire::decode_server_packet(bytes.data(), bytes.size(), p);
        a.assemble(p, 0, f);
    }
    const auto t0 = std::chrono::steady_clock::now();
    std::int64_t sink = 0;
    for (int i = 0; i < iters; ++i) {
        wire::decode_server_packet(bytes.data(), bytes.size(), p);
        a.assemble(p, 0, f);
        sink += f.valid_count();
    }
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (sink < 0) std::puts("");
    return s / iters * 1e6;
}

}  // namespace

int main(int argc, char** argv) {
    const double seconds = argc > 1 ? std::atof(argv[1]) : 10;
    const int nclients = argc > 2 ? std::atoi(argv[2]) : 10;
    const int markers = argc > 3 ? std::atoi(argv[3]) : 73;
    const double rate = argc > 4 ? std::atof(argv[4]) : 120;

    // The server runs in its own process so its CPU time is measured alone.
    int to_parent[2], to_child[2];
    if (pipe(to_parent) != 0 || pipe(to_child) != 0) return 1;
    const pid_t pid = fork();
    if (pid == 0) {
        std::vector<double> jitter_ms;
        jitter_ms.reserve(static_cast<std::size_t>(seconds * rate * 2 + 100));
        std::mutex m;
        ServerOptions so;
        so.port = 0;
        so.loop = true;
        double t0_abs = 0;  // the scheduler's t0 on the shared monotonic clock
        so.on_frame = [&](std::int64_t, double due, double sent) {
            const double now = mono_s();
            std::lock_guard lock(m);
            if (jitter_ms.empty()) t0_abs = now - sent;
            jitter_ms.push_back((sent - due) * 1e3);
        };
        ViconServer server(take_script(face_take(markers, 1200, rate), "Face", rate), so);
        rusage r0{};
        getrusage(RUSAGE_SELF, &r0);
        const double w0 = mono_s();
        server.start();
        char line[128];
        const int len = std::snprintf(line, sizeof line, "%d\n", server.port());
        if (write(to_parent[1], line, static_cast<std::size_t>(len)) != len) _exit(1);
        char go = 0;
        if (read(to_child[0], &go, 1) != 1) _exit(1);  // parent: done
        const double w1 = mono_s();
        rusage r1{};
        getrusage(RUSAGE_SELF, &r1);
        const auto s = server.stats();
        server.stop();
        auto tv = [](const timeval& t) { return t.tv_sec + t.tv_usec * 1e-6; };
        const double cpu = (tv(r1.ru_utime) - tv(r0.ru_utime)) + (tv(r1.ru_stime) - tv(r0.ru_stime));
        std::lock_guard lock(m);
        nlohmann::json j = {{"cpu_percent_one_core", 100.0 * cpu / (w1 - w0)},
                            {"send_jitter_ms", {{"p50", pct(jitter_ms, 0.5)}, {"p99", pct(jitter_ms, 0.99)}}},
                            {"frames_scheduled", s.frames_scheduled},
                            {"t0", t0_abs},
                            {"packets_sent", s.packets_sent},
                            {"queue_overflows", s.queue_overflows}};
        const std::string out = j.dump() + "\n";
        if (write(to_parent[1], out.data(), out.size()) < 0) _exit(1);
        _exit(0);
    }
    FILE* from_child = fdopen(to_parent[0], "r");
    int port = 0;
    if (std::fscanf(from_child, "%d", &port) != 1) return 1;

    MonoClock clock;
    std::vector<std::unique_ptr<ViconClient>> clients;
    for (int i = 0; i < nclients; ++i) {
        ClientOptions co;
        co.port = port;
        co.clock = &clock;
        co.next_timeout_s = 0.5;
        co.ping_every_s = 0;
        clients.push_back(std::make_unique<ViconClient>(co));
        clients.back()->start();
    }
    // Frame number F is due at t0 + (F - 1) / rate on the server's schedule (t0 reported by the
    // server process at the end; CLOCK_MONOTONIC is shared by both processes).
    std::vector<std::vector<std::pair<std::int64_t, double>>> rx(static_cast<std::size_t>(nclients));
    std::vector<std::thread> readers;
    const double stop_at = mono_s() + seconds;
    for (int i = 0; i < nclients; ++i)
        readers.emplace_back([&, i] {
            auto& c = *clients[static_cast<std::size_t>(i)];
            while (mono_s() < stop_at)
                if (auto f = c.next()) rx[static_cast<std::size_t>(i)].push_back({f->index, f->receive_time_s});
        });
    for (auto& t : readers) t.join();
    std::uint64_t dropped = 0, frames = 0;
    for (auto& c : clients) {
        c->stop();
        dropped += c->stats().dropped;
        frames += c->stats().frames;
    }
    if (write(to_child[1], "x", 1) != 1) return 1;
    char buf[4096] = {0};
    do {  // skip the rest of the port line
        if (!std::fgets(buf, sizeof buf, from_child)) return 1;
    } while (buf[0] != '{');
    int status = 0;
    waitpid(pid, &status, 0);
    auto server = nlohmann::json::parse(buf);
    const double t0_hint = server["t0"].get<double>();

    std::vector<double> lat_ms;
    for (const auto& v : rx)
        for (const auto& [idx, t] : v) lat_ms.push_back((t - (t0_hint + static_cast<double>(idx - 1) / rate)) * 1e3);

    const double decode_us = decode_us_per_frame(markers);
    nlohmann::json out = {
        {"seconds", seconds},
        {"clients", nclients},
        {"markers", markers},
        {"rate_hz", rate},
        {"server", server},
        {"client_frames_received", frames},
        {"client_frames_dropped", dropped},
        {"end_to_end_latency_ms", {{"p50", pct(lat_ms, 0.5)}, {"p99", pct(lat_ms, 0.99)}, {"max", pct(lat_ms, 1.0)}}},
        {"client_decode_us_per_frame", decode_us},
        {"goals", {{"decode_us", 20}, {"latency_p99_ms", 2}, {"server_cpu_percent", 10}}}};
    std::printf("%s\n", out.dump(2).c_str());
    return 0;
}
