// mofrag stream W.csv --live-link HOST:PORT --osc HOST:PORT: a Live Link Face CSV played out in
// real time to character engines.
#include <cstdio>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>

#include "app/commands.h"
#include "app/output_json.h"
#include "capture/feed_stop.h"
#include "core/error.h"
#include "replay/live_link_csv.h"
#include "stream/outputs.h"
#include "stream/play.h"
#include "stream/udp_out.h"

namespace mofrag::app {

namespace {

struct StreamArgs {
    std::string csv, live_link, osc, subject = "mofrag", device_id, osc_prefix = "/mofrag";
    double rate = 60;
    bool loop = false, osc_messages = false, json = false;
};

int run_stream(const StreamArgs& a) {
    stream::OutputOptions oo;
    oo.live_link = a.live_link;
    oo.osc = a.osc;
    oo.subject = a.subject;
    oo.device_id = a.device_id;
    oo.osc_prefix = a.osc_prefix;
    oo.osc_messages = a.osc_messages;
    oo.rate_hz = a.rate;
    const std::vector<std::unique_ptr<stream::FaceOutput>> outputs = stream::open_outputs(oo);
    const std::vector<FaceWeights> frames = replay::read_live_link_csv(a.csv, a.rate);
    if (frames.empty()) throw FormatError(a.csv, "no frames to play");

    std::vector<stream::FaceOutput*> raw;
    for (auto& o : outputs) raw.push_back(o.get());
    capture::install_stop_signals();
    stream::PlayOptions options;
    options.loop = a.loop;
    const stream::PlaySummary s = stream::play_weights(frames, options, raw, [] { return capture::stop_requested(); });

    if (a.json) {
        nlohmann::json j = {{"csv", a.csv},
                            {"frames", s.frames},
                            {"passes", s.passes},
                            {"elapsed_s", s.elapsed_s},
                            {"rate_hz", a.rate},
                            {"stopped", s.stopped},
                            {"latency_ms", {{"p50", s.latency.p50_ms}, {"p99", s.latency.p99_ms}, {"max", s.latency.max_ms}}},
                            {"late_ms_max", s.late_ms_max}};
        j["outputs"] = outputs_json(outputs);
        std::cout << j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace) << '\n';
        return 0;
    }
    const double fps = s.elapsed_s > 0 && s.frames > 1 ? (s.frames - 1) / s.elapsed_s : 0;
    std::printf("%s: %lld frames in %.2f s (%.1f frames/s, %d pass%s%s)\n", a.csv.c_str(), static_cast<long long>(s.frames),
                s.elapsed_s, fps, s.passes, s.passes == 1 ? "" : "es", s.stopped ? ", stopped" : "");
    for (auto& o : outputs) {
        const auto st = o->stats();
        std::printf("%s: %lld datagrams, %lld bytes, %lld send errors\n", o->describe().c_str(),
                    static_cast<long long>(st.datagrams), static_cast<long long>(st.bytes), static_cast<long long>(st.errors));
    }
    std::printf("encode+send per frame: p50 %.3f ms, p99 %.3f ms, max %.3f ms; latest frame %.2f ms behind its time\n",
                s.latency.p50_ms, s.latency.p99_ms, s.latency.max_ms, s.late_ms_max);
    return 0;
}

}  // namespace

void add_stream_command(CLI::App& app, Run& run) {
    auto* sub = app.add_subcommand("stream", "Play a Live Link Face CSV of weights to Live Link Face (UDP) and OSC receivers");
    auto a = std::make_shared<StreamArgs>();
    sub->add_option("csv", a->csv, "W.csv: Live Link Face CSV (from `mofrag solve` or the iOS app)")->required();
    sub->add_option("--live-link", a->live_link, "HOST:PORT of a Live Link Face receiver (Unreal's default port 11111)");
    sub->add_option("--osc", a->osc, "HOST:PORT of an OSC receiver (/mofrag/face/<Shape> f, /mofrag/head/rotation fff, …)");
    sub->add_option("--rate", a->rate, "frames per second of the CSV's timecodes and of the playback (default 60)");
    sub->add_option("--subject", a->subject, "Live Link subject name (default mofrag)");
    sub->add_option("--device-id", a->device_id, "Live Link device id (default: a new random UUID)");
    sub->add_option("--osc-prefix", a->osc_prefix, "first part of every OSC address (default /mofrag)");
    sub->add_flag("--osc-messages", a->osc_messages, "send each OSC message as its own datagram (default: one bundle per frame)");
    sub->add_flag("--loop", a->loop, "start again after the last frame until Ctrl-C");
    sub->add_flag("--json", a->json, "print the summary as JSON");
    sub->callback([&run, a] { run = [a]() -> int { return run_stream(*a); }; });
}

}  // namespace mofrag::app
