#include <csignal>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <vector>
#include <iostream>
#include <memory>
#include <string>

#include "align/label.h"
#include "app/commands.h"
#include "capture/vicon_client.h"
#include "hardware/trigger.h"
#include "core/error.h"
#include "replay/wav.h"
#include "session/session.h"
#include "synth/corpus_build.h"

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
    bool no_label = false;
    std::string voice = "kal_diphone";
    std::vector<std::string> lexicons;
    std::string add_to;
    std::string trigger;
};

/// Labels a take as it is written (NAME.TextGrid + NAME.label.json beside it). A take that
/// cannot be labelled (an unknown word, no sound) is kept and said so; the session goes on.
void label_take(const session::TakeRecord& t, const align::LabelOptions& options,
                const std::function<void(const std::string&)>& ui) {
    if (!t.audio_error.empty()) {
        ui("label " + t.name + ": not labelled (no sound: " + t.audio_error + ")");
        return;
    }
    try {
        const align::Alignment a = align::label(replay::read_wav(t.wav), t.text, options);
        align::write_label(align::label_files(t.c3d), a);
        char score[32];
        std::snprintf(score, sizeof score, "%.2f", a.score);
        ui("label " + t.name + ": score " + score + (a.flagged ? ", FLAGGED: " + a.reason : ", ok"));
    } catch (const Error& e) {
        ui("label " + t.name + ": not labelled: " + e.what());
    }
}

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
    align::LabelOptions lo;
    lo.voice = a.voice;
    for (const auto& f : a.lexicons)
        for (const auto& [word, phones] : align::read_lexicon(f)) lo.lexicon[word] = phones;
    std::string why;
    if (!lo.valid(&why)) throw UsageError(why);
    if (!a.no_label) o.on_take = [lo, ui = o.ui](const session::TakeRecord& t) { label_take(t, lo, ui); };
    // A pedal fails at once, before the feed is reached, and nothing is recorded without it.
    std::shared_ptr<hardware::UsbTrigger> trigger;
    if (!a.trigger.empty()) {
        const hardware::TriggerSpec spec = hardware::parse_trigger_spec(a.trigger);
        trigger = std::make_shared<hardware::UsbTrigger>(
            spec, spec.map_path.empty() ? hardware::default_pedal_map() : hardware::read_button_map(spec.map_path));
        o.external_commands = [trigger, ui = o.ui] {
            for (const auto& m : trigger->messages()) ui(m);
            std::vector<std::string> out;
            for (hardware::TriggerAction act : trigger->poll()) {
                switch (act) {
                    case hardware::TriggerAction::toggle: out.push_back(""); break;
                    case hardware::TriggerAction::next: out.push_back("n"); break;
                    case hardware::TriggerAction::retake: out.push_back("r"); break;
                    case hardware::TriggerAction::skip: out.push_back("s"); break;
                    default: out.push_back(std::string(hardware::action_name(act))); break;
                }
            }
            return out;
        };
    }
    if (!a.add_to.empty()) {
        const std::filesystem::path corpus = a.add_to;
        if (!std::filesystem::exists(corpus / "units.mfdb"))
            throw UsageError("--add-to " + a.add_to + ": no units.mfdb there (build the corpus first with `mofrag corpus build`)");
        // Accepting is the operator's word: a flagged take accepted on the key is added.
        o.on_accept = [corpus, ui = o.ui](const session::TakeRecord& t) {
            try {
                synth::AddOptions ao;
                ao.accept = true;
                ao.rename = true;
                const auto r = synth::add_to_corpus(corpus, {t.c3d}, ao);
                ui("corpus: " + t.name + " added as " + r.takes.at(0).name + ", diphones " +
                   std::to_string(r.before.distinct_diphones) + " -> " + std::to_string(r.after.distinct_diphones));
                return true;
            } catch (const Error& e) {
                ui("corpus: " + t.name + " not added: " + e.what());
                return false;
            }
        };
    }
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
    sub->add_flag("--no-label", a->no_label, "do not label the takes (NAME.TextGrid, NAME.label.json) as they are written");
    sub->add_option("--voice", a->voice, "Festival voice of the labelling reference (default kal_diphone)");
    sub->add_option("--lexicon", a->lexicons, "file of `word PHONES` lines for words no dictionary holds (repeatable)");
    sub->add_option("--trigger", a->trigger, "USB HID pedal or button box VID:PID[:MAP.json] (see `mofrag devices`)");
    sub->add_option("--add-to", a->add_to, "corpus folder (with units.mfdb) that an accepted take (key a) is added to");
    sub->callback([a, &run] { run = [a] { return run_session_command(*a); }; });
}

}  // namespace mofrag::app
