#include <cstdio>
#include <iostream>
#include <nlohmann/json.hpp>
#include <string>

#include "app/commands.h"
#include "capture/feed_stop.h"
#include "capture/recorder.h"
#include "capture/session_log.h"
#include "capture/vicon_frames.h"
#include "capture/vicon_server.h"
#include "capture/vicon_wire.h"
#include "core/error.h"

namespace mofrag::app {

namespace {

struct ReplayArgs {
    std::string session;
    bool serve = false;
    std::string out;
    capture::ServerOptions options;
    bool json = false;
};

// The frame packets of a session, with their receive times.
std::vector<capture::TimedPacket> frame_packets(const capture::SessionLog& log, std::int64_t* bad) {
    std::vector<capture::TimedPacket> out;
    capture::wire::ServerPacket p;
    for (const auto& r : log.records) {
        if (r.kind != capture::LogRecordKind::Packet) continue;
        const auto st = capture::wire::decode_server_packet(r.bytes.data(), r.bytes.size(), p);
        if (!st.ok()) {
            ++*bad;
            continue;
        }
        if (!p.frame_id) continue;  // ObjectEnums, ping echoes
        out.push_back({r.time_s, r.bytes});
    }
    return out;
}

int run_replay(const ReplayArgs& a) {
    if (a.serve == !a.out.empty()) throw UsageError("give exactly one of --serve or --out");
    const auto log = capture::read_session_log(a.session);
    if (log.truncated)
        std::fprintf(stderr, "mofrag: warning: %s: last record cut short (recording was killed); skipped\n",
                     a.session.c_str());
    std::int64_t bad = 0;
    auto packets = frame_packets(log, &bad);
    if (bad > 0) std::fprintf(stderr, "mofrag: warning: %s: %lld malformed packets skipped\n", a.session.c_str(),
                              static_cast<long long>(bad));
    if (packets.empty()) throw FormatError(a.session, "the session log holds no frame packets");
    if (!a.out.empty()) {
        capture::FrameAssembler assembler;
        capture::Recorder recorder(a.out);
        capture::wire::ServerPacket p;
        MarkerFrame f;
        for (const auto& tp : packets) {
            capture::wire::decode_server_packet(tp.bytes.data(), tp.bytes.size(), p);
            if (!assembler.assemble(p, tp.time_s, f)) continue;
            recorder.append(f, assembler.layout(), assembler.rate_hz());
        }
        recorder.close();
        const auto& r = recorder.stats();
        if (a.json)
            std::cout << nlohmann::json{{"out", a.out}, {"frames", r.frames}, {"gap_frames", r.gap_frames},
                                        {"skipped", r.skipped}, {"markers", assembler.layout().size()},
                                        {"rate_hz", assembler.rate_hz()}}
                             .dump()
                      << '\n';
        else
            std::cout << "mofrag replay: " << a.out << ": " << r.frames << " frames (" << r.gap_frames
                      << " gap frames occluded, " << r.skipped << " repeated skipped), "
                      << assembler.layout().size() << " markers at " << assembler.rate_hz() << " Hz\n";
        return 0;
    }
    std::string why;
    if (!a.options.valid(&why)) throw UsageError(why);
    const std::size_t n = packets.size();
    capture::install_stop_signals();
    capture::ViconServer server(capture::packet_script(std::move(packets)), a.options);
    server.start();
    std::printf("mofrag replay: listening on %s:%d (%zu frame packets with their recorded timing%s)\n",
                a.options.host.c_str(), server.port(), n, a.options.loop ? ", looping" : "");
    std::fflush(stdout);
    while (!capture::stop_requested()) {
        if (server.wait(0.2)) {
            server.wait(0.5);
            break;
        }
    }
    const auto s = server.stats();
    server.stop();
    if (a.json)
        std::cout << nlohmann::json{{"port", server.port()}, {"frames_scheduled", s.frames_scheduled},
                                    {"packets_sent", s.packets_sent}, {"clients_accepted", s.clients_accepted}}
                         .dump()
                  << '\n';
    return 0;
}

}  // namespace

void add_replay_command(CLI::App& app, Run& run) {
    auto a = std::make_shared<ReplayArgs>();
    auto* sub = app.add_subcommand("replay", "Re-serve or convert a raw session log (.mfl)");
    sub->add_option("session", a->session, "session log written by `mofrag record --raw`")->required();
    sub->add_flag("--serve", a->serve, "serve it again as a feed, with its original timing");
    sub->add_option("--out", a->out, "convert it to a C3D take");
    sub->add_option("--port", a->options.port, "TCP port for --serve (0: any free port, printed)")->capture_default_str();
    sub->add_option("--host", a->options.host, "address to bind for --serve")->capture_default_str();
    sub->add_flag("--loop", a->options.loop, "with --serve: restart at the end");
    sub->add_flag("--json", a->json, "print the summary as JSON");
    sub->callback([a, &run] { run = [a] { return run_replay(*a); }; });
}

}  // namespace mofrag::app
