#include "app/commands.h"
#include "core/error.h"

namespace mofrag::app {

void add_record_command(CLI::App& app, Run& run) {
    auto* sub = app.add_subcommand("record", "Record a Vicon DataStream feed to C3D (and a raw session log)");
    sub->callback([&run] { run = [] () -> int { throw Error("'record' is not available in this build yet"); }; });
}

}  // namespace mofrag::app
