#include "app/commands.h"
#include "core/error.h"

namespace mofrag::app {

void add_inspect_command(CLI::App& app, Run& run) {
    auto* sub = app.add_subcommand("inspect", "Summarise a C3D, TRC, TextGrid or OBJ file");
    sub->callback([&run] { run = [] () -> int { throw Error("'inspect' is not available in this build yet"); }; });
}

}  // namespace mofrag::app
