#include <cstdio>
#include <iostream>
#include <nlohmann/json.hpp>
#include <string>

#include "app/commands.h"
#include "capture/feed_record.h"
#include "capture/feed_stop.h"
#include "capture/session_log.h"
#include "capture/vicon_server.h"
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

int run_replay(const ReplayArgs& a) {
    if (a.serve == !a.out.empty()) throw UsageError("give exactly one of --serve or --out");
    capture::SessionLogReadOptions ro;
    ro.resync = true;  // a damaged stretch costs its own records, not the rest of the log
    const auto log = capture::read_session_log(a.session, ro);
    if (log.truncated)
        std::fprintf(stderr, "mofrag: warning: %s: last record cut short (recording was killed); skipped\n",
                     a.session.c_str());
    if (log.damaged_stretches > 0)
        std::fprintf(stderr,
                     "mofrag: warning: %s: byte %lld: damaged records: skipped %llu bytes in %llu damaged stretch%s, "
                     "kept %zu records\n",
                     a.session.c_str(), static_cast<long long>(log.first_damage_offset),
                     static_cast<unsigned long long>(log.skipped_bytes),
                     static_cast<unsigned long long>(log.damaged_stretches), log.damaged_stretches == 1 ? "" : "es",
                     log.records.size());
    if (!a.out.empty()) {
        const auto c = capture::convert_session_log(log, a.out, a.session);
        if (c.malformed_packets > 0)
            std::fprintf(stderr, "mofrag: warning: %s: %lld malformed packets skipped\n", a.session.c_str(),
                         static_cast<long long>(c.malformed_packets));
        const auto& r = c.file;
        if (a.json)
            std::cout << nlohmann::json{{"out", a.out}, {"frames", r.frames}, {"gap_frames", r.gap_frames},
                                        {"skipped", r.skipped}, {"segments", r.segments},
                                        {"outage_frames", r.outage_frames}, {"markers", c.markers},
                                        {"rate_hz", c.rate_hz}, {"skipped_bytes", log.skipped_bytes},
                                        {"damaged_stretches", log.damaged_stretches}}
                             .dump(-1, ' ', false, nlohmann::json::error_handler_t::replace)
                      << '\n';
        else
            std::cout << "mofrag replay: " << a.out << ": " << r.frames << " frames (" << r.gap_frames
                      << " gap frames occluded, " << r.skipped << " repeated skipped), " << c.markers
                      << " markers at " << c.rate_hz << " Hz\n";
        return 0;
    }
    std::int64_t bad = 0;
    auto packets = capture::session_frame_packets(log, &bad);
    if (bad > 0) std::fprintf(stderr, "mofrag: warning: %s: %lld malformed packets skipped\n", a.session.c_str(),
                              static_cast<long long>(bad));
    if (packets.empty()) throw FormatError(a.session, "the session log holds no frame packets");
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
            if (!server.drain(5.0)) std::fprintf(stderr, "mofrag: replay: a client did not take the last frames within 5 s\n");
            break;
        }
    }
    const auto s = server.stats();
    server.stop();
    if (a.json)
        std::cout << nlohmann::json{{"port", server.port()}, {"frames_scheduled", s.frames_scheduled},
                                    {"packets_sent", s.packets_sent}, {"clients_accepted", s.clients_accepted}}
                         .dump(-1, ' ', false, nlohmann::json::error_handler_t::replace)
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
    sub->add_flag("--wait-client", a->options.wait_client, "with --serve: start when the first client asks for frames");
    sub->add_option("--max-clients", a->options.max_clients, "with --serve: refuse connections past this many")
        ->capture_default_str();
    sub->add_flag("--json", a->json, "print the summary as JSON");
    sub->callback([a, &run] { run = [a] { return run_replay(*a); }; });
}

}  // namespace mofrag::app
