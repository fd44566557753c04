#include "app/commands.h"
#include "core/error.h"

namespace mofrag::app {

void add_demo_command(CLI::App& app, Run& run) {
    auto* sub = app.add_subcommand("demo", "Run the end-to-end demonstration on the built-in data");
    sub->callback([&run] { run = [] () -> int { throw Error("'demo' is not available in this build yet"); }; });
}

}  // namespace mofrag::app
