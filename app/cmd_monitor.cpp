#include "app/commands.h"
#include "core/error.h"

namespace mofrag::app {

void add_monitor_command(CLI::App& app, Run& run) {
    auto* sub = app.add_subcommand("monitor", "Connect to a Vicon DataStream feed and report live statistics");
    sub->callback([&run] { run = [] () -> int { throw Error("'monitor' is not available in this build yet"); }; });
}

}  // namespace mofrag::app
