#pragma once
// Each subcommand lives in its own app/cmd_NAME.cpp and is thin: parse, build Options,
// validate, run. add_NAME_command registers it; when it is chosen, its callback stores the
// job in `run`, which main() calls after parsing (so exceptions reach one handler).
#include <CLI/CLI.hpp>
#include <functional>

namespace mofrag::app {

using Run = std::function<int()>;

void add_inspect_command(CLI::App& app, Run& run);
void add_convert_command(CLI::App& app, Run& run);
void add_serve_command(CLI::App& app, Run& run);
void add_monitor_command(CLI::App& app, Run& run);
void add_record_command(CLI::App& app, Run& run);
void add_replay_command(CLI::App& app, Run& run);
void add_clean_command(CLI::App& app, Run& run);
void add_deform_command(CLI::App& app, Run& run);
void add_bind_command(CLI::App& app, Run& run);
void add_simulate_command(CLI::App& app, Run& run);
void add_corpus_command(CLI::App& app, Run& run);
void add_synth_command(CLI::App& app, Run& run);
void add_eval_command(CLI::App& app, Run& run);
void add_view_command(CLI::App& app, Run& run);
void add_render_command(CLI::App& app, Run& run);
void add_demo_command(CLI::App& app, Run& run);
void add_check_command(CLI::App& app, Run& run);
void add_devices_command(CLI::App& app, Run& run);
void add_session_command(CLI::App& app, Run& run);
void add_label_command(CLI::App& app, Run& run);
void add_stream_command(CLI::App& app, Run& run);
void add_export_gltf_command(CLI::App& app, Run& run);
void add_solve_command(CLI::App& app, Run& run);
void add_puppet_command(CLI::App& app, Run& run);
void add_realism_command(CLI::App& app, Run& run);

}  // namespace mofrag::app
