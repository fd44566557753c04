// mofrag puppet: a live feed solved to ARKit weights and sent to character engines.
#include <cstdio>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <tuple>

#include "app/commands.h"
#include "app/output_json.h"
#include "capture/feed_stop.h"
#include "capture/vicon_client.h"
#include "core/error.h"
#include "live/puppet.h"
#include "stream/outputs.h"

namespace mofrag::app {

namespace {

struct PuppetArgs {
    std::string feed, binding, rig;
    stream::OutputOptions out;
    double seconds = 0, feed_timeout = 5;
    std::int64_t frames = 0;
    bool json = false;
};

int run_puppet(const PuppetArgs& a) {
    live::PuppetJob job;
    std::tie(job.host, job.port) = capture::parse_feed_address(a.feed);
    if (!(a.feed_timeout > 0)) throw UsageError("--feed-timeout must be > 0 s");
    const auto outputs = stream::open_outputs(a.out);
    for (const auto& o : outputs) job.outputs.push_back(o.get());
    job.binding = a.binding;
    job.rig = a.rig;
    job.seconds = a.seconds;
    job.max_frames = a.frames;
    job.feed_timeout_s = a.feed_timeout;
    capture::install_stop_signals();
    job.stop = [] { return capture::stop_requested(); };
    job.log = [](const std::string& line) { std::cerr << "mofrag: " << line << '\n'; };
    const live::PuppetSummary s = live::run_puppet(job);
    const char* end = s.feed_ended ? "the feed ended" : "stopped";
    if (a.json) {
        nlohmann::json j = {{"feed", s.feed},
                            {"frames", s.frames},
                            {"invalid_frames", s.invalid_frames},
                            {"seconds", s.seconds},
                            {"feed_rate_hz", s.feed_rate_hz},
                            {"dropped", s.dropped},
                            {"markers", s.markers},
                            {"active_shapes", s.active_shapes},
                            {"mean_solve_us", s.mean_solve_us},
                            {"max_solve_us", s.max_solve_us},
                            {"latency_ms", {{"p50", s.latency.p50_ms}, {"p99", s.latency.p99_ms}, {"max", s.latency.max_ms}}},
                            {"end", end}};
        j["outputs"] = outputs_json(outputs);
        std::cout << j.dump() << '\n';
        return 0;
    }
    std::printf("%s: %lld frames in %.1f s (%s), %d markers, %d shapes solved, solve %.0f us mean; feed receive -> sent "
                "p50 %.2f ms, p99 %.2f ms\n",
                s.feed.c_str(), static_cast<long long>(s.frames), s.seconds, end, s.markers, s.active_shapes,
                s.mean_solve_us, s.latency.p50_ms, s.latency.p99_ms);
    for (const auto& o : outputs) {
        const auto st = o->stats();
        std::printf("  %s: %lld datagrams, %lld send errors\n", o->describe().c_str(), static_cast<long long>(st.datagrams),
                    static_cast<long long>(st.errors));
    }
    return 0;
}

}  // namespace

void add_puppet_command(CLI::App& app, Run& run) {
    auto a = std::make_shared<PuppetArgs>();
    auto* sub = app.add_subcommand(
        "puppet",
        "Drive a character live: a Vicon DataStream feed through the live path, solved to ARKit blendshape "
        "weights and head pose for a rig, sent as Live Link Face packets and/or OSC every frame");
    sub->add_option("--feed", a->feed, "Vicon DataStream feed HOST[:PORT] (port default 801)")->required();
    sub->add_option("--binding", a->binding, "BINDING.json from `mofrag bind` onto the rig's neutral mesh")->required();
    sub->add_option("--rig", a->rig, "rig folder: a neutral OBJ and ARKit-named shape OBJs")->required();
    sub->add_option("--live-link", a->out.live_link, "send Live Link Face packets to HOST:PORT (Unreal: 11111)");
    sub->add_option("--osc", a->out.osc, "send OSC to HOST:PORT");
    sub->add_option("--subject", a->out.subject, "Live Link subject name")->capture_default_str();
    sub->add_option("--rate", a->out.rate_hz, "frame rate Live Link packets announce")->capture_default_str();
    sub->add_flag("--osc-messages", a->out.osc_messages, "one OSC datagram per message instead of a bundle per frame");
    sub->add_option("--seconds", a->seconds, "stop after this long (0: until the feed ends or Ctrl-C)")->capture_default_str();
    sub->add_option("--frames", a->frames, "stop after this many frames (0: no limit)")->capture_default_str();
    sub->add_option("--feed-timeout", a->feed_timeout, "seconds to wait for the feed's first frame")->capture_default_str();
    sub->add_flag("--json", a->json, "print the summary as JSON");
    sub->callback([a, &run] { run = [a] { return run_puppet(*a); }; });
}

}  // namespace mofrag::app
