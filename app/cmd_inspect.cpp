#include <iostream>
#include <map>
#include <memory>

#include "app/commands.h"
#include "replay/inspect.h"

namespace mofrag::app {

namespace {

struct InspectArgs {
    std::string file;
    bool json = false;
    replay::InspectOptions options;
};

int run_inspect(const InspectArgs& a) {
    const nlohmann::json report = replay::inspect_file(a.file, a.options);
    std::cout << (a.json ? replay::inspect_json_text(report) + "\n" : replay::inspect_text(report));
    return 0;
}

}  // namespace

void add_inspect_command(CLI::App& app, Run& run) {
    using Zeros = replay::C3dReadOptions::ZeroSamples;
    auto args = std::make_shared<InspectArgs>();
    auto* sub = app.add_subcommand("inspect", "Summarise a C3D, TRC, TextGrid or OBJ file");
    sub->add_option("file", args->file, "file to summarise (.c3d, .trc, .TextGrid, .obj)")->required();
    sub->add_flag("--json", args->json, "print the summary as one JSON object");
    sub->add_flag("--strict", args->options.strict, "reject badly formatted files instead of reading what is readable");
    sub->add_option("--zeros", args->options.zeros, "C3D samples at exactly (0, 0, 0): occluded (default) or valid")
        ->transform(CLI::CheckedTransformer(std::map<std::string, Zeros>{{"occluded", Zeros::Occluded}, {"valid", Zeros::Valid}}));
    sub->callback([&run, args] { run = [args]() -> int { return run_inspect(*args); }; });
}

}  // namespace mofrag::app
