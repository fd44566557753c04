#include <unistd.h>

#include <iostream>
#include <string>

#include "app/commands.h"
#include "app/feed_args.h"
#include "capture/feed_monitor.h"
#include "capture/feed_record.h"
#include "capture/feed_stop.h"

namespace mofrag::app {

namespace {

struct MonitorArgs : FeedArgs {
    MonitorArgs() { idle_s = 10; }
    bool json = false;
};

int run_monitor(const MonitorArgs& a) {
    // The recording loop with nothing to record: the same stop conditions, the same counters.
    capture::FeedRecordOptions o;
    o.client = client_options(a, 0.2);
    o.frames = a.frames;
    o.seconds = a.seconds;
    o.idle_s = a.idle_s;
    o.progress = isatty(2) != 0;
    o.command = "monitor";
    capture::install_stop_signals();
    const capture::FeedSummary s = capture::record_feed(o).feed;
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
