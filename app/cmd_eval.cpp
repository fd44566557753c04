#include "app/commands.h"
#include "core/error.h"

namespace mofrag::app {

void add_eval_command(CLI::App& app, Run& run) {
    auto* sub = app.add_subcommand("eval", "Evaluation harnesses (eval synth)");
    sub->callback([&run] { run = [] () -> int { throw Error("'eval' is not available in this build yet"); }; });
}

}  // namespace mofrag::app
