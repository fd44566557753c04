#include <nlohmann/json.hpp>

#include <cstdio>
#include <iostream>

#include "app/commands.h"
#include "app/view_adapter.h"
#include "capture/vicon_client.h"
#include "core/error.h"
#include "replay/wav.h"
#include "viewer/audio_player.h"
#include "viewer/viewer.h"

namespace mofrag::app {

namespace {

struct ViewArgs {
    std::string input;
    std::string feed;
    std::string rig = "procedural";
    std::string mesh, layout;
    std::string method = "bids";
    std::string size = "1280x800";
    std::string screenshot;
    std::int64_t after_frames = 30;
    std::int64_t record_after_frames = -1;
    std::int64_t exit_after_frames = -1;
    std::int64_t resize_after_frames = -1;
    std::string record_dir = ".";
    std::string record;
    std::string audio_device = "default";
    bool no_audio = false;
    bool wireframe = false;
    bool show_surface = false;
    bool no_triangulation = false;
    bool json = false;
};

std::pair<int, int> parse_size(const std::string& s) {
    int w = 0, h = 0;
    char x = 0;
    if (std::sscanf(s.c_str(), "%d%c%d", &w, &x, &h) != 3 || (x != 'x' && x != 'X') || w < 64 || h < 64 ||
        w > 8192 || h > 8192)
        throw UsageError("--size must be WIDTHxHEIGHT with 64..8192 pixels, got '" + s + "'");
    return {w, h};
}

int run_view(const ViewArgs& a) {
    if (a.input.empty() == a.feed.empty()) throw UsageError("view needs exactly one of INPUT or --feed HOST[:PORT]");
    auto method = deform::method_from_name(a.method);
    if (!method) throw UsageError("--method must be bids, rbf or linear");
    viewer::ViewerOptions vo;
    std::tie(vo.width, vo.height) = parse_size(a.size);
    vo.screenshot = a.screenshot;
    vo.screenshot_after_frames = a.after_frames;
    vo.record_after_frames = a.record_after_frames;
    vo.exit_after_frames = a.exit_after_frames;
    vo.resize_after_frames = a.resize_after_frames;
    vo.render.wireframe = a.wireframe;
    vo.render.control_surface = a.show_surface;
    vo.render.triangulation = !a.no_triangulation;
    std::string why;
    if (!vo.valid(&why)) throw UsageError(why);
    std::optional<std::filesystem::path> record_path;
    if (!a.record.empty()) record_path = a.record;

    if (!a.feed.empty()) {
        auto [host, port] = capture::parse_feed_address(a.feed);
        vo.title = "mofrag view - feed " + a.feed;
        vo.first_state_timeout_s = 30;
        viewer::Viewer v(vo);  // fails early (no display) before connecting
        FeedRunner::Options fo;
        fo.host = host;
        fo.port = port;
        fo.rig = a.mesh.empty() ? a.rig : "none";
        fo.method = *method;
        fo.record_dir = a.record_dir;
        fo.record_path = record_path;
        FeedRunner runner(fo, [&v](std::shared_ptr<const viewer::ViewState> s) { v.publish(std::move(s)); });
        runner.start();
        viewer::ViewerSummary s = v.run(&runner);
        runner.stop();
        auto lat = runner.latencies_ms();
        double mean = 0;
        for (double l : lat) mean += l;
        if (!lat.empty()) mean /= static_cast<double>(lat.size());
        if (a.json) {
            nlohmann::json j{{"ui_frames", s.ui_frames}, {"states_seen", s.states_seen}, {"seconds", s.seconds},
                             {"ui_fps", s.ui_fps}, {"state_fps", s.state_fps}, {"gl_renderer", s.gl_renderer},
                             {"frames_processed", runner.frames_processed()}, {"latency_mean_ms", mean},
                             {"build_ms", runner.mean_build_ms()},
                             {"screenshot", s.screenshot_written ? a.screenshot : ""},
                             {"recorded", runner.recorded_path()}, {"width", s.width}, {"height", s.height},
                             {"ms_per_frame", {{"upload", s.upload_ms}, {"scene", s.scene_ms}, {"panels", s.panels_ms},
                                               {"swap", s.swap_ms}}}};
            std::cout << j.dump() << '\n';
        } else {
            std::printf("view: %lld UI frames in %.1f s (%.1f fps, %s), %lld feed frames, latency %.2f ms mean\n",
                        static_cast<long long>(s.ui_frames), s.seconds, s.ui_fps, s.gl_renderer.c_str(),
                        static_cast<long long>(runner.frames_processed()), mean);
            if (s.screenshot_written) std::printf("screenshot: %s\n", a.screenshot.c_str());
            if (!runner.recorded_path().empty()) std::printf("recorded: %s\n", runner.recorded_path().c_str());
        }
        return 0;
    }

    ViewInput in = load_view_input(a.input);
    vo.title = "mofrag view - " + in.source;
    viewer::Viewer v(vo);
    std::string note;
    std::optional<std::filesystem::path> mesh, layout;
    if (!a.mesh.empty()) mesh = a.mesh;
    if (!a.layout.empty()) layout = a.layout;
    auto face = face_for(in.take.layout, a.rig, mesh, layout, *method, &note);
    if (!face && !note.empty()) std::fprintf(stderr, "mofrag: view: markers only (%s)\n", note.c_str());
    // The audio plays where a device opens; otherwise the take plays silently, said once.
    std::unique_ptr<viewer::AudioPlayer> audio;
    std::string audio_line, audio_error;
    if (in.audio && !a.no_audio) {
        try {
            viewer::AudioOptions ao;
            ao.device = a.audio_device;
            audio = std::make_unique<viewer::AudioPlayer>(replay::read_wav(*in.audio), ao);
            audio_line = "audio: " + in.audio->filename().string() + " on ALSA '" + a.audio_device + "'";
        } catch (const std::exception& e) {
            audio_error = e.what();
            std::fprintf(stderr, "mofrag: view: audio off, playing silently (%s)\n", audio_error.c_str());
            audio_line = "audio off: " + audio_error;
        }
    } else if (in.audio) {
        audio_line = "audio off (--no-audio)";
    }
    TakePlayer player(std::move(in.take), in.source, std::move(face),
                      [&v](std::shared_ptr<const viewer::ViewState> s) { v.publish(std::move(s)); }, a.record_dir,
                      record_path);
    player.set_audio(audio.get(), audio_line);
    player.start();
    viewer::ViewerSummary s = v.run(&player);
    player.stop();
    if (a.json) {
        nlohmann::json j{{"ui_frames", s.ui_frames}, {"states_seen", s.states_seen}, {"seconds", s.seconds},
                         {"ui_fps", s.ui_fps}, {"state_fps", s.state_fps}, {"gl_renderer", s.gl_renderer},
                         {"screenshot", s.screenshot_written ? a.screenshot : ""}, {"recorded", player.recorded_path()},
                         {"width", s.width}, {"height", s.height},
                             {"ms_per_frame", {{"upload", s.upload_ms}, {"scene", s.scene_ms}, {"panels", s.panels_ms},
                                               {"swap", s.swap_ms}}}};
        if (in.audio) {
            j["audio"] = {{"file", in.audio->string()},
                          {"device", a.audio_device},
                          {"playing", audio != nullptr},
                          {"error", audio_error},
                          {"position_s", audio ? audio->position_s() : 0.0},
                          {"written_s", audio ? audio->written_s() : 0.0}};
        }
        std::cout << j.dump() << '\n';
    } else {
        std::printf("view: %lld UI frames in %.1f s (%.1f fps, %s)\n", static_cast<long long>(s.ui_frames), s.seconds,
                    s.ui_fps, s.gl_renderer.c_str());
        if (s.screenshot_written) std::printf("screenshot: %s\n", a.screenshot.c_str());
        if (!player.recorded_path().empty()) std::printf("recorded: %s\n", player.recorded_path().c_str());
    }
    return 0;
}

}  // namespace

void add_view_command(CLI::App& app, Run& run) {
    auto a = std::make_shared<ViewArgs>();
    auto* sub = app.add_subcommand("view", "Open the capture monitor window on a take, a synthesis output or a live feed");
    sub->add_option("input", a->input, "Take (.c3d, .trc) or synthesis output folder");
    sub->add_option("--feed", a->feed, "Live feed HOST[:PORT] (Vicon DataStream; default port 801)");
    sub->add_option("--rig", a->rig, "Face rig: procedural, a rig folder, or none")->capture_default_str();
    sub->add_option("--mesh", a->mesh, "Face mesh OBJ (with --layout)");
    sub->add_option("--layout", a->layout, "Layout JSON binding markers to mesh vertices");
    sub->add_option("--method", a->method, "Deformer: bids, rbf, linear")->capture_default_str();
    sub->add_option("--size", a->size, "Window size WIDTHxHEIGHT")->capture_default_str();
    sub->add_option("--screenshot", a->screenshot, "Write the window as PNG after --after-frames frames, then close");
    sub->add_option("--after-frames", a->after_frames, "Frames drawn before the screenshot")->capture_default_str();
    sub->add_option("--record-after-frames", a->record_after_frames, "Press the record button after N frames");
    sub->add_option("--exit-after-frames", a->exit_after_frames, "Close after N frames");
    sub->add_option("--resize-after-frames", a->resize_after_frames, "Resize the window to 640x480 after N frames")
        ->group("");
    sub->add_option("--record-dir", a->record_dir, "Folder for recordings (view_DATE_TIME.c3d)")->capture_default_str();
    sub->add_option("--record", a->record, "Record to this C3D file instead");
    sub->add_option("--audio-device", a->audio_device, "ALSA PCM for the audio of a synthesis output")
        ->capture_default_str();
    sub->add_flag("--no-audio", a->no_audio, "Do not play the audio");
    sub->add_flag("--wireframe", a->wireframe, "Start with the wireframe on");
    sub->add_flag("--show-surface", a->show_surface, "Start with the Bezier control surface drawn (key S)");
    sub->add_flag("--no-triangulation", a->no_triangulation, "Start with the control triangulation hidden (key T)");
    sub->add_flag("--json", a->json, "Print the summary as JSON");
    sub->callback([&run, a] { run = [a] { return run_view(*a); }; });
}

}  // namespace mofrag::app
