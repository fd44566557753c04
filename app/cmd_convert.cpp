#include "app/commands.h"
#include "core/error.h"

namespace mofrag::app {

void add_convert_command(CLI::App& app, Run& run) {
    auto* sub = app.add_subcommand("convert", "Convert between C3D and TRC (or normalise a C3D)");
    sub->callback([&run] { run = [] () -> int { throw Error("'convert' is not available in this build yet"); }; });
}

}  // namespace mofrag::app
