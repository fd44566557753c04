#include "app/commands.h"
#include "core/error.h"

namespace mofrag::app {

void add_replay_command(CLI::App& app, Run& run) {
    auto* sub = app.add_subcommand("replay", "Re-serve or convert a raw session log");
    sub->callback([&run] { run = [] () -> int { throw Error("'replay' is not available in this build yet"); }; });
}

}  // namespace mofrag::app
