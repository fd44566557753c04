#include "app/commands.h"
#include "core/error.h"

namespace mofrag::app {

void add_serve_command(CLI::App& app, Run& run) {
    auto* sub = app.add_subcommand("serve", "Serve a take as a Vicon DataStream-compatible feed");
    sub->callback([&run] { run = [] () -> int { throw Error("'serve' is not available in this build yet"); }; });
}

}  // namespace mofrag::app
