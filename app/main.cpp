#include <csignal>
#include <cstdio>
#include <exception>

#include "app/commands.h"
#include "core/error.h"

int main(int argc, char** argv) {
    using namespace mofrag::app;
    // A file-size limit (ulimit -f) makes a write fail with EFBIG, reported like a full disk,
    // instead of killing the process part-way through a file.
    std::signal(SIGXFSZ, SIG_IGN);
    CLI::App app{"mofrag: facial motion capture, BIDs face deformation and visual speech from motion fragments"};
    app.name("mofrag");
    app.require_subcommand(1);
    app.set_version_flag("--version", "mofrag 0.1.0");
    Run run;
    add_inspect_command(app, run);
    add_convert_command(app, run);
    add_serve_command(app, run);
    add_monitor_command(app, run);
    add_record_command(app, run);
    add_session_command(app, run);
    add_replay_command(app, run);
    add_clean_command(app, run);
    add_deform_command(app, run);
    add_bind_command(app, run);
    add_simulate_command(app, run);
    add_corpus_command(app, run);
    add_synth_command(app, run);
    add_eval_command(app, run);
    add_view_command(app, run);
    add_render_command(app, run);
    add_demo_command(app, run);
    add_check_command(app, run);
    add_devices_command(app, run);
    add_label_command(app, run);
    add_stream_command(app, run);
    add_export_gltf_command(app, run);
    add_solve_command(app, run);
    add_puppet_command(app, run);
    add_realism_command(app, run);
    try {
        app.parse(argc, argv);
    } catch (const CLI::CallForHelp& e) {
        return app.exit(e);
    } catch (const CLI::CallForAllHelp& e) {
        return app.exit(e);
    } catch (const CLI::CallForVersion& e) {
        return app.exit(e);
    } catch (const CLI::ParseError& e) {
        std::fprintf(stderr, "mofrag: %s (see mofrag --help)\n", e.what());
        return 2;
    }
    if (!run) return 0;
    try {
        return run();
    } catch (const mofrag::UsageError& e) {
        std::fprintf(stderr, "mofrag: %s\n", e.what());
        return 2;
    } catch (const std::exception& e) {
        std::fprintf(stderr, "mofrag: %s\n", e.what());
        return 1;
    }
}
