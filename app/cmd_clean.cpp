#include "app/commands.h"
#include "core/error.h"

namespace mofrag::app {

void add_clean_command(CLI::App& app, Run& run) {
    auto* sub = app.add_subcommand("clean", "Filter, gap-fill and stabilise a take");
    sub->callback([&run] { run = [] () -> int { throw Error("'clean' is not available in this build yet"); }; });
}

}  // namespace mofrag::app
