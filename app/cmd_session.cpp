#include <csignal>
#include <iostream>
#include <memory>
#include <string>

#include "app/commands.h"
#include "capture/vicon_client.h"
#include "core/error.h"
#include "session/session.h"

namespace mofrag::app {

namespace {

struct SessionArgs {
    std::string feed;
    std::string corpus;
    std::string prompts;
    std::string audio_device = "default";
    int audio_rate = 48000;
    std::string audio_in;
    bool vad = false;
    double vad_db = -35;
    double feed_timeout_s = 5;
    bool json = false;
};

int run_session_command(const SessionArgs& a) {
    session::SessionOptions o;
    const auto [host, port] = capture::parse_feed_address(a.feed);
    o.host = host;
    o.port = port;
    o.corpus = a.corpus;
    o.prompts = a.prompts;
    o.audio_device = a.audio_device;
    o.audio_rate = a.audio_rate;
    if (!a.audio_in.empty()) o.audio_in = a.audio_in;
    o.vad = a.vad;
    o.vad_threshold_db = a.vad_db;
    o.feed_timeout_s = a.feed_timeout_s;
    const bool json = a.json;
    o.ui = [json](const std::string& line) { (json ? std::cerr : std::cout) << line << std::endl; };
    // A file-size limit makes writes fail with EFBIG (reported) instead of killing the process.
    std::signal(SIGXFSZ, SIG_IGN);
    const auto s = session::run_session(o, std::cin);
    if (json)
        std::cout << session::summary_json(s) << '\n';
    else
        std::cout << "mofrag session: " << s.takes.size() << " take(s) written, " << s.recorded << "/" << s.prompts
                  << " prompts recorded, " << s.skipped << " skipped" << (s.finished ? " (finished)" : "") << '\n';
    return 0;
}

}  // namespace

void add_session_command(CLI::App& app, Run& run) {
    auto a = std::make_shared<SessionArgs>();
    auto* sub = app.add_subcommand("session", "Record one take per prompt (markers + audio) into a corpus folder");
    sub->add_option("--feed", a->feed, "Vicon DataStream feed HOST[:PORT] (port default 801)")->required();
    sub->add_option("--corpus", a->corpus, "folder the takes and session.json go to")->required();
    sub->add_option("--prompts", a->prompts, "prompts file, one a line")->required();
    sub->add_option("--audio-device", a->audio_device, "ALSA capture device (default: default)");
    sub->add_option("--audio-rate", a->audio_rate, "capture rate, Hz (default 48000)");
    sub->add_option("--audio-in", a->audio_in, "a rehearsal WAV paired with the feed instead of a device");
    sub->add_flag("--vad", a->vad, "start and stop takes by voice activity");
    sub->add_option("--vad-db", a->vad_db, "voice level, dBFS RMS (default -35)");
    sub->add_option("--feed-timeout", a->feed_timeout_s, "seconds to wait for the first frame (default 5)");
    sub->add_flag("--json", a->json, "print the summary as JSON (the prompts go to stderr)");
    sub->callback([a, &run] { run = [a] { return run_session_command(*a); }; });
}

}  // namespace mofrag::app
