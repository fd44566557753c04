#include "app/commands.h"
#include "core/error.h"

namespace mofrag::app {

void add_view_command(CLI::App& app, Run& run) {
    auto* sub = app.add_subcommand("view", "Open the capture monitor window");
    sub->callback([&run] { run = [] () -> int { throw Error("'view' is not available in this build yet"); }; });
}

}  // namespace mofrag::app
