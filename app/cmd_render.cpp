#include "app/commands.h"
#include "core/error.h"

namespace mofrag::app {

void add_render_command(CLI::App& app, Run& run) {
    auto* sub = app.add_subcommand("render", "Render a take, a point cache or a synthesis output to MP4 or PNGs");
    sub->callback([&run] { run = [] () -> int { throw Error("'render' is not available in this build yet"); }; });
}

}  // namespace mofrag::app
