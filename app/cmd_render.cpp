#include <nlohmann/json.hpp>

#include <chrono>
#include <cstdio>
#include <iostream>

#include "app/commands.h"
#include "core/error.h"
#include "live/tracks.h"
#include "replay/frame_range.h"
#include "replay/json_file.h"
#include "replay/video_table.h"
#include "viewer/video.h"

namespace mofrag::app {

namespace {

struct RenderArgs {
    std::string input, out, side, audio, rig = "procedural", mesh, layout, binding, method = "bids", size = "1280x720";
    std::string up_axis = "auto", camera = "front", frames;
    std::string video_table;            // --side-by-side-video's value ("" = beside the input)
    CLI::Option* side_video = nullptr;  // given at all?
    double fps = 30, rate = 0;
    bool markers = false, json = false;
};

// The reference video's table for --side-by-side-video: the one named, else TAKE.video.json
// beside the take. Throws IoError / FormatError / UsageError (one line).
std::shared_ptr<const VideoTable> side_video_table(const RenderArgs& a) {
    std::filesystem::path table = a.video_table;
    if (table.empty()) {
        std::error_code ec;
        if (std::filesystem::is_directory(a.input, ec))
            throw UsageError("--side-by-side-video: " + a.input + " is a folder; name its TABLE.json");
        table = replay::video_table_path_for(a.input);
        if (!std::filesystem::exists(table, ec))
            throw IoError(table, "no reference video table beside the take (--side-by-side-video TABLE.json names one)");
    }
    return std::make_shared<const VideoTable>(replay::read_video_table(table));
}

int run_render(const RenderArgs& a) {
    viewer::VideoJob job;
    job.out = a.out;
    job.fps = a.fps;
    char sep = 0;
    if (std::sscanf(a.size.c_str(), "%d%c%d", &job.width, &sep, &job.height) != 3 || (sep != 'x' && sep != 'X'))
        throw UsageError("--size must be WIDTHxHEIGHT, got '" + a.size + "'");
    job.markers = a.markers;
    const auto up = viewer::up_axis_from_name(a.up_axis);
    if (!up) throw UsageError("--up-axis must be auto, y or z, got '" + a.up_axis + "'");
    job.up_axis = *up;
    const auto camera = viewer::camera_view_from_name(a.camera);
    if (!camera) throw UsageError("--camera must be front, side or three-quarter, got '" + a.camera + "'");
    job.camera = *camera;
    std::string why;
    if (!job.valid(&why)) throw UsageError(why);
    const auto method = deform::method_from_name(a.method);
    if (!method) throw UsageError("--method must be bids, rbf or linear");
    if (!(a.rate >= 0)) throw UsageError("--rate must be > 0 Hz");
    if (a.side_video && a.side_video->count() > 0) job.reference_video = side_video_table(a);
    const auto t0 = std::chrono::steady_clock::now();
    live::RenderRequest r;
    r.input = a.input;
    if (!a.side.empty()) r.side = a.side;
    r.rig = a.rig;
    if (!a.mesh.empty()) r.mesh = a.mesh;
    if (!a.layout.empty()) r.layout = a.layout;
    if (!a.binding.empty()) r.binding = a.binding;
    if (!a.audio.empty()) r.audio = a.audio;
    r.pc2_rate_hz = a.rate;
    if (!a.frames.empty()) r.frames = replay::parse_frame_range(a.frames);
    r.engine.method = *method;
    live::RenderInputs in = live::prepare_render(r);
    if (!in.note.empty()) std::fprintf(stderr, "mofrag: render: markers only (%s)\n", in.note.c_str());
    job.main = in.main.get();
    job.side = in.side.get();
    job.audio = in.audio;
    job.audio_s = in.audio_s;
    const viewer::VideoSummary s = viewer::render_video(job);
    const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const std::string audio = in.audio && in.temp_wav.empty() ? in.audio->string() : in.audio ? "(embedded)" : "";
    if (a.json) {
        nlohmann::json j{{"out", s.out.string()},      {"frames", s.frames},     {"fps", s.fps},
                         {"duration_s", s.duration_s}, {"audio", audio},         {"audio_s", in.audio_s},
                         {"seconds", secs},            {"gl_renderer", s.gl_renderer},
                         {"face", in.main->has_face()}, {"input_rate_hz", in.input_rate_hz},
                         {"reference_video", job.reference_video ? replay::json_path(job.reference_video->video) : ""}};
        std::cout << j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace) << '\n';
    } else {
        std::printf("render: %lld frames at %g fps (%.3f s%s) -> %s in %.1f s\n", static_cast<long long>(s.frames),
                    s.fps, s.duration_s, in.audio ? ", with audio" : "", s.out.string().c_str(), secs);
    }
    return 0;
}

}  // namespace

void add_render_command(CLI::App& app, Run& run) {
    auto a = std::make_shared<RenderArgs>();
    auto* sub = app.add_subcommand("render", "Render a take, a point cache or a synthesis output to MP4 or PNGs");
    sub->add_option("input", a->input, "Take (.c3d, .trc), point cache (.pc2, with --mesh) or synthesis output folder")
        ->required();
    sub->add_option("--out", a->out, "OUT.mp4, or OUT_DIR/ for a PNG sequence")->required();
    sub->add_option("--rig", a->rig, "Face rig: procedural, a rig folder, or none")->capture_default_str();
    sub->add_option("--mesh", a->mesh, "Face mesh OBJ (with --layout; alone for a .pc2: its topology)");
    sub->add_option("--layout", a->layout, "Layout JSON binding markers to mesh vertices");
    sub->add_option("--binding", a->binding, "BINDING.json from `mofrag bind` (instead of --rig/--mesh/--layout)");
    sub->add_option("--method", a->method, "Deformer: bids, rbf, linear")->capture_default_str();
    sub->add_option("--fps", a->fps, "Video frame rate")->capture_default_str();
    sub->add_option("--rate", a->rate,
                    "Frames per second of a .pc2 input (default: its frames spread over the audio, else 60)");
    sub->add_option("--size", a->size, "WIDTHxHEIGHT (even)")->capture_default_str();
    sub->add_option("--frames", a->frames, "A:B: render only frames A..B of the take (inclusive frame numbers; A: or :B open)");
    sub->add_option("--audio", a->audio, "WAV to mux (default: the input's own)");
    sub->add_option("--side-by-side", a->side, "Second input rendered on the right half");
    a->side_video = sub->add_option("--side-by-side-video", a->video_table,
                                    "Reference video on the right half, in step with the take (TABLE.json; "
                                    "default: TAKE.video.json beside the take)")
                        ->expected(0, 1)
                        ->excludes("--side-by-side");
    sub->add_flag("--markers", a->markers, "Overlay the markers on the face");
    sub->add_option("--up-axis", a->up_axis,
                    "Display up: auto (takes and feeds are Z-up; a mesh alone: from its shape), y or z")
        ->capture_default_str();
    sub->add_option("--camera", a->camera, "Camera framed on the face: front, side or three-quarter")
        ->capture_default_str();
    sub->add_flag("--json", a->json, "Print the summary as JSON");
    sub->callback([&run, a] { run = [a] { return run_render(*a); }; });
}

}  // namespace mofrag::app
