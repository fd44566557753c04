#include "app/commands.h"
#include "core/error.h"

namespace mofrag::app {

void add_corpus_command(CLI::App& app, Run& run) {
    auto* sub = app.add_subcommand("corpus", "Build or inspect a unit database from a corpus folder");
    sub->callback([&run] { run = [] () -> int { throw Error("'corpus' is not available in this build yet"); }; });
}

}  // namespace mofrag::app
