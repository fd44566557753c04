#include <cstdio>
#include <iostream>
#include <nlohmann/json.hpp>
#include <string>

#include "app/commands.h"
#include "capture/feed_stop.h"
#include "capture/vicon_server.h"
#include "core/error.h"
#include "replay/c3d.h"
#include "replay/frame_range.h"

namespace mofrag::app {

namespace {

struct ServeArgs {
    std::string take;
    capture::ServerOptions options;
    double rate_hz = 0;
    bool restamp = false;
    std::string subject, frames;
    bool json = false;
};

int run_serve(const ServeArgs& a) {
    std::string why;
    if (!a.options.valid(&why)) throw UsageError(why);
    if (a.rate_hz < 0) throw UsageError("--rate must be > 0");
    if (a.restamp && !(a.rate_hz > 0)) throw UsageError("--restamp needs --rate");
    Take take = replay::read_c3d(a.take);
    if (!a.frames.empty()) take = replay::cut_take(std::move(take), replay::parse_frame_range(a.frames));
    std::string subject = a.subject;
    if (subject.empty()) {
        auto it = take.metadata.find("subject");
        subject = it != take.metadata.end() && !it->second.empty() ? it->second
                                                                   : std::filesystem::path(a.take).stem().string();
    }
    const std::int64_t frames = take.frame_count();
    const int markers = take.marker_count();
    const double rate = a.rate_hz > 0 ? a.rate_hz : take.rate_hz;
    // --rate sets the pace; the rate clients are told (and record) stays the take's own
    // unless --restamp says otherwise.
    const double announced = a.restamp ? a.rate_hz : (take.rate_hz > 0 ? take.rate_hz : rate);
    capture::install_stop_signals();
    capture::ViconServer server(capture::take_script(std::move(take), subject, a.rate_hz, announced), a.options);
    server.start();
    // The first line names the bound port (so --port 0 can be used by scripts and tests).
    std::printf("mofrag serve: listening on %s:%d (subject %s, %d markers, %lld frames at %g Hz, announced as %g Hz%s%s)\n",
                a.options.host.c_str(), server.port(), subject.c_str(), markers, static_cast<long long>(frames),
                rate, announced, a.options.loop ? ", looping" : "",
                a.options.wait_client ? ", starting with the first client" : "");
    std::fflush(stdout);
    while (!capture::stop_requested()) {
        if (server.wait(0.2)) {
            // Every queued frame reaches its client before the connections close.
            if (!server.drain(5.0)) std::fprintf(stderr, "mofrag: serve: a client did not take the last frames within 5 s\n");
            break;
        }
    }
    const auto s = server.stats();
    server.stop();
    if (a.json) {
        nlohmann::json j = {{"port", server.port()},
                            {"frames_scheduled", s.frames_scheduled},
                            {"frames_dropped", s.frames_dropped},
                            {"packets_sent", s.packets_sent},
                            {"clients_accepted", s.clients_accepted},
                            {"queue_overflows", s.queue_overflows},
                            {"malformed_requests", s.malformed_requests},
                            {"forced_disconnects", s.forced_disconnects},
                            {"pings_echoed", s.pings_echoed},
                            {"clients_refused", s.clients_refused},
                            {"idle_timeouts", s.idle_timeouts},
                            {"request_timeouts", s.request_timeouts},
                            {"stalled", s.stalled},
                            {"accept_errors", s.accept_errors}};
        std::cout << j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace) << '\n';
    } else {
        std::printf("mofrag serve: %llu frames scheduled, %llu dropped (--drop), %llu packets sent to %llu clients, "
                    "%llu queue overflows, %llu malformed requests\n",
                    static_cast<unsigned long long>(s.frames_scheduled),
                    static_cast<unsigned long long>(s.frames_dropped),
                    static_cast<unsigned long long>(s.packets_sent),
                    static_cast<unsigned long long>(s.clients_accepted),
                    static_cast<unsigned long long>(s.queue_overflows),
                    static_cast<unsigned long long>(s.malformed_requests));
    }
    return 0;
}

}  // namespace

void add_serve_command(CLI::App& app, Run& run) {
    auto a = std::make_shared<ServeArgs>();
    auto* sub = app.add_subcommand("serve", "Serve a take as a Vicon DataStream-compatible feed");
    sub->add_option("take", a->take, "C3D take to serve")->required();
    sub->add_option("--port", a->options.port, "TCP port (0: any free port, printed)")->capture_default_str();
    sub->add_option("--host", a->options.host, "address to bind (default loopback only)")->capture_default_str();
    sub->add_option("--rate", a->rate_hz, "pace, frames per second (default: the take's rate)");
    sub->add_flag("--restamp", a->restamp, "announce --rate as the feed's frame rate (default: the take's own rate)");
    sub->add_flag("--wait-client", a->options.wait_client, "start the take when the first client asks for frames");
    sub->add_option("--max-clients", a->options.max_clients, "refuse connections past this many")->capture_default_str();
    sub->add_option("--idle-timeout", a->options.idle_timeout_s, "drop a client silent this long, s (0: never)")
        ->capture_default_str();
    sub->add_option("--request-timeout", a->options.request_timeout_s,
                    "drop a client whose request stays unfinished, or that asks for nothing, this long, s (0: never)")
        ->capture_default_str();
    sub->add_option("--frames", a->frames, "A:B: serve only frames A..B (inclusive frame numbers; A: or :B open)");
    sub->add_flag("--loop", a->options.loop, "restart at the end (frame numbers keep rising)");
    sub->add_option("--subject", a->subject, "subject name (default: the file's stem)");
    sub->add_option("--drop", a->options.drop_probability, "drop frames with this probability");
    sub->add_option("--jitter", a->options.jitter_ms, "delay each frame by up to this many ms");
    sub->add_option("--disconnect-every", a->options.disconnect_every_s, "close every connection this often, s");
    sub->add_option("--queue", a->options.queue_frames, "per-client queue bound, frames")->capture_default_str();
    sub->add_option("--seed", a->options.seed, "random seed for --drop and --jitter");
    sub->add_flag("--json", a->json, "print the final summary as JSON");
    sub->callback([a, &run] { run = [a] { return run_serve(*a); }; });
}

}  // namespace mofrag::app
