#include <iostream>
#include <memory>
#include <string>

#include "app/commands.h"
#include "app/session_args.h"
#include "core/error.h"
#include "session/session.h"

namespace mofrag::app {

namespace {

struct SessionCommandArgs : SessionArgs {
    std::string feed;
    bool json = false;
    bool strict = false;
};

int run_session_command(const SessionCommandArgs& a) {
    session::SessionOptions o = session_options(a, a.feed);
    const bool json = a.json;
    o.ui = [json](const std::string& line) { (json ? std::cerr : std::cout) << line << std::endl; };
    const auto s = session::run_session(o, std::cin);
    if (json)
        std::cout << session::summary_json(s) << '\n';
    else
        std::cout << session_summary_line(s) << '\n';
    if (a.strict && s.flagged > 0)
        throw Error(std::to_string(s.flagged) + " of " + std::to_string(s.labelled) +
                    " labelled takes flagged as not matching their prompt (--strict; takes and labels are kept)");
    return 0;
}

}  // namespace

void add_session_command(CLI::App& app, Run& run) {
    auto a = std::make_shared<SessionCommandArgs>();
    auto* sub = app.add_subcommand("session", "Record one take per prompt (markers + audio) into a corpus folder");
    sub->add_option("--feed", a->feed, "Vicon DataStream feed HOST[:PORT] (port default 801)")->required();
    add_session_options(sub, *a, "--corpus", true);
    sub->add_flag("--json", a->json, "print the summary as JSON (the prompts go to stderr)");
    sub->add_flag("--strict", a->strict, "exit 1 when a take was flagged as not matching its prompt (after the summary)");
    sub->callback([a, &run] { run = [a] { return run_session_command(*a); }; });
}

}  // namespace mofrag::app
