#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <iostream>
#include <string>

#include "app/commands.h"
#include "app/feed_args.h"
#include "capture/feed_monitor.h"
#include "capture/feed_stop.h"
#include "capture/vicon_client.h"
#include "core/error.h"

namespace mofrag::app {

namespace {

struct MonitorArgs : FeedArgs {
    MonitorArgs() { idle_s = 10; }
    bool json = false;
};

int run_monitor(const MonitorArgs& a) {
    const capture::ClientOptions o = client_options(a, 0.2);
    capture::install_stop_signals();
    capture::ViconClient client(o);
    capture::FeedMonitor monitor;
    client.start();
    const bool live = isatty(2) != 0;
    using clock = std::chrono::steady_clock;
    const auto t0 = clock::now();
    auto last_frame = t0, last_print = t0;
    std::int64_t count = 0;
    while (!capture::stop_requested()) {
        const auto now = clock::now();
        if (a.seconds > 0 && std::chrono::duration<double>(now - t0).count() >= a.seconds) break;
        if (a.idle_s > 0 && std::chrono::duration<double>(now - last_frame).count() >= a.idle_s) break;
        auto f = client.next();
        if (f) {
            monitor.add(*f, client.layout());
            last_frame = clock::now();
            if (a.frames > 0 && ++count >= a.frames) break;
        } else if (client.finished()) {
            break;
        }
        if (live && std::chrono::duration<double>(clock::now() - last_print).count() >= 1.0) {
            last_print = clock::now();
            std::fprintf(stderr, "\r%s", capture::summary_line(monitor.summary(client.stats(), client.rate_hz())).c_str());
        }
    }
    client.stop();
    auto s = monitor.summary(client.stats(), client.rate_hz());
    if (live) std::fprintf(stderr, "\n");
    // No feed at all is one line on stderr, not a summary of nothing.
    if (s.frames == 0 && !client.failure().empty()) throw Error("monitor: cannot reach the feed " + client.failure());
    if (a.json)
        std::cout << capture::summary_json(s) << '\n';
    else
        std::cout << capture::summary_line(s) << '\n';
    return s.frames > 0 ? 0 : 1;
}

}  // namespace

void add_monitor_command(CLI::App& app, Run& run) {
    auto a = std::make_shared<MonitorArgs>();
    auto* sub = app.add_subcommand("monitor", "Connect to a Vicon DataStream feed and show live statistics");
    add_feed_options(sub, *a);
    sub->add_flag("--json", a->json, "print the summary as JSON");
    sub->callback([a, &run] { run = [a] { return run_monitor(*a); }; });
}

}  // namespace mofrag::app
