#include "app/commands.h"
#include "core/error.h"

namespace mofrag::app {

void add_deform_command(CLI::App& app, Run& run) {
    auto* sub = app.add_subcommand("deform", "Drive a face mesh from markers with the BIDs deformer");
    sub->callback([&run] { run = [] () -> int { throw Error("'deform' is not available in this build yet"); }; });
}

}  // namespace mofrag::app
