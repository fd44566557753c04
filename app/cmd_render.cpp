#include <nlohmann/json.hpp>

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cstdio>
#include <iostream>

#include "app/commands.h"
#include "app/view_adapter_render.h"
#include "core/error.h"
#include "replay/wav.h"

namespace mofrag::app {

namespace {

struct RenderArgs {
    std::string input, out, side, audio;
    std::string rig = "procedural";
    std::string mesh, layout;
    std::string method = "bids";
    std::string size = "1280x720";
    double fps = 30;
    double rate = 0;
    bool markers = false;
    bool json = false;
};

int run_render(const RenderArgs& a) {
    RenderJob job;
    job.out = a.out;
    job.fps = a.fps;
    int x = 0;
    char sep = 0;
    if (std::sscanf(a.size.c_str(), "%d%c%d", &job.width, &sep, &job.height) != 3 || (sep != 'x' && sep != 'X'))
        throw UsageError("--size must be WIDTHxHEIGHT, got '" + a.size + "'");
    (void)x;
    job.markers = a.markers;
    if (!a.audio.empty()) job.audio = a.audio;
    auto method = deform::method_from_name(a.method);
    if (!method) throw UsageError("--method must be bids, rbf or linear");
    std::string why;
    if (!job.valid(&why)) throw UsageError(why);
    const auto t0 = std::chrono::steady_clock::now();

    std::optional<std::filesystem::path> mesh, layout;
    if (!a.mesh.empty()) mesh = a.mesh;
    if (!a.layout.empty()) layout = a.layout;
    // A .pc2 point cache is drawn as it is on --mesh's topology: no markers, no deformer.
    auto is_pc2 = [](const std::string& p) {
        std::string e = std::filesystem::path(p).extension().string();
        std::transform(e.begin(), e.end(), e.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
        return e == ".pc2";
    };
    if (!(a.rate >= 0)) throw UsageError("--rate must be > 0 Hz");
    auto load = [&](const std::string& path) {
        if (!is_pc2(path)) return load_view_input(path);
        if (!mesh) throw UsageError(path + ": a point cache needs --mesh NEUTRAL.obj (its topology)");
        // The cache has no clock of its own: --rate, else spread over the audio, else 60 Hz.
        double rate = a.rate;
        if (!(rate > 0)) {
            ViewInput probe = load_point_cache(path, *mesh, 60);
            std::optional<std::filesystem::path> wav = job.audio ? job.audio : probe.audio;
            double audio_s = wav ? replay::read_wav(*wav).duration_s() : 0;
            rate = audio_s > 0 ? static_cast<double>(probe.cache->frames.size()) / audio_s : 60;
            probe.cache->rate_hz = rate;
            return probe;
        }
        return load_point_cache(path, *mesh, rate);
    };
    ViewInput main = load(a.input);
    std::string note;
    std::unique_ptr<FaceDriver> face;
    if (!main.cache) {
        face = face_for(main.take.layout, a.rig, mesh, layout, *method, &note);
        if (!face && !note.empty()) std::fprintf(stderr, "mofrag: render: markers only (%s)\n", note.c_str());
    }
    job.main = &main;
    job.main_face = face.get();
    ViewInput other;
    std::unique_ptr<FaceDriver> other_face;
    if (!a.side.empty()) {
        other = load(a.side);
        if (!other.cache) other_face = face_for(other.take.layout, a.rig, mesh, layout, *method, &note);
        job.side = &other;
        job.side_face = other_face.get();
    }
    RenderSummary s = render_video(job);
    const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (a.json) {
        nlohmann::json j{{"out", s.out.string()},       {"frames", s.frames},   {"fps", s.fps},
                         {"duration_s", s.duration_s},  {"audio", s.audio ? s.audio->string() : ""},
                         {"audio_s", s.audio_s},        {"seconds", secs},      {"gl_renderer", s.gl_renderer},
                         {"face", face != nullptr || main.cache.has_value()},
                         {"input_rate_hz", main.cache ? main.cache->rate_hz : main.take.rate_hz}};
        std::cout << j.dump() << '\n';
    } else {
        std::printf("render: %lld frames at %g fps (%.3f s%s) -> %s in %.1f s\n", static_cast<long long>(s.frames),
                    s.fps, s.duration_s, s.audio ? ", with audio" : "", s.out.string().c_str(), secs);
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
    sub->add_option("--method", a->method, "Deformer: bids, rbf, linear")->capture_default_str();
    sub->add_option("--fps", a->fps, "Video frame rate")->capture_default_str();
    sub->add_option("--rate", a->rate,
                    "Frames per second of a .pc2 input (default: its frames spread over the audio, else 60)");
    sub->add_option("--size", a->size, "WIDTHxHEIGHT (even)")->capture_default_str();
    sub->add_option("--audio", a->audio, "WAV to mux (default: the input's own)");
    sub->add_option("--side-by-side", a->side, "Second input rendered on the right half");
    sub->add_flag("--markers", a->markers, "Overlay the markers on the face");
    sub->add_flag("--json", a->json, "Print the summary as JSON");
    sub->callback([&run, a] { run = [a] { return run_render(*a); }; });
}

}  // namespace mofrag::app
