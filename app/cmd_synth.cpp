#include "app/commands.h"
#include "core/error.h"

namespace mofrag::app {

void add_synth_command(CLI::App& app, Run& run) {
    auto* sub = app.add_subcommand("synth", "Animate new text from motion fragments");
    sub->callback([&run] { run = [] () -> int { throw Error("'synth' is not available in this build yet"); }; });
}

}  // namespace mofrag::app
