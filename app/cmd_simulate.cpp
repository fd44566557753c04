#include "app/commands.h"
#include "core/error.h"

namespace mofrag::app {

void add_simulate_command(CLI::App& app, Run& run) {
    auto* sub = app.add_subcommand("simulate", "Generate the built-in speaking actor's corpus");
    sub->callback([&run] { run = [] () -> int { throw Error("'simulate' is not available in this build yet"); }; });
}

}  // namespace mofrag::app
