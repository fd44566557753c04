#include <cmath>
#include <cstdio>
#include <cstring>
#include <sstream>
#include <unistd.h>

#include "app/view_adapter_render.h"
#include "core/error.h"
#include "core/progress.h"
#include "replay/wav.h"
#include "viewer/offscreen.h"

namespace mofrag::app {

namespace fs = std::filesystem;

bool RenderJob::valid(std::string* why) const {
    auto fail = [&](const std::string& w) {
        if (why) *why = w;
        return false;
    };
    if (!(fps > 0 && fps <= 240)) return fail("--fps must be in (0, 240]");
    if (width < 16 || height < 16 || width > 8192 || height > 8192) return fail("--size must be 16..8192 pixels");
    if (width % 2 || height % 2) return fail("--size must have even width and height (H.264 4:2:0)");
    if (out.empty()) return fail("--out is required");
    return true;
}

bool is_png_sequence(const fs::path& out) {
    const std::string s = out.string();
    if (!s.empty() && s.back() == '/') return true;
    std::error_code ec;
    if (fs::is_directory(out, ec)) return true;
    return !out.has_extension();
}

namespace {

std::string shell_quote(const std::string& s) {
    std::string q = "'";
    for (char c : s) {
        if (c == '\'')
            q += "'\\''";
        else
            q += c;
    }
    return q + "'";
}

// One input of the video: its take, its face, a builder and the camera fixed at frame 0.
struct Track {
    const ViewInput* in = nullptr;
    FaceDriver* face = nullptr;
    std::unique_ptr<ViewStateBuilder> builder;
    viewer::Camera camera;
    bool framed = false;
    std::shared_ptr<viewer::ViewState> state_at(double t_s) {
        if (in->cache) {
            const PointCache& c = *in->cache;
            auto row = static_cast<std::int64_t>(std::floor(t_s * c.rate_hz + 1e-9));
            row = std::clamp<std::int64_t>(row, 0, static_cast<std::int64_t>(c.frames.size()) - 1);
            auto s = std::make_shared<viewer::ViewState>();
            s->mesh = c.mesh;
            s->V = c.frames[static_cast<size_t>(row)];
            s->frame_index = row;
            s->position = row;
            s->time_s = static_cast<double>(row) / c.rate_hz;
            s->rate_hz = c.rate_hz;
            if (!framed) {
                camera = viewer::Camera::framing(*s);
                framed = true;
            }
            return s;
        }
        const Take& take = in->take;
        const double rate = take.rate_hz > 0 ? take.rate_hz : 60;
        auto row = static_cast<std::int64_t>(std::floor(t_s * rate + 1e-9));
        row = std::clamp<std::int64_t>(row, 0, take.frame_count() - 1);
        auto s = builder->build(take.frames[static_cast<size_t>(row)]);
        if (!framed) {
            camera = viewer::Camera::framing(*s);
            framed = true;
        }
        return s;
    }
};

}  // namespace

RenderSummary render_video(const RenderJob& job) {
    std::string why;
    if (!job.valid(&why)) throw UsageError(why);
    if (!job.main || job.main->empty()) throw UsageError("render: the input has no frames");
    if (job.side && job.side->empty()) throw UsageError("render: the --side-by-side input has no frames");
    RenderSummary sum;
    sum.out = job.out;
    sum.fps = job.fps;

    // The audio decides the length when there is one (so the video matches it to a frame).
    std::optional<fs::path> audio = job.audio;
    fs::path temp_wav;
    if (!audio && job.main->audio) audio = job.main->audio;
    if (!audio && job.main->take.audio && !job.main->take.audio->samples.empty()) {
        temp_wav = fs::temp_directory_path() / ("mofrag_render_" + std::to_string(::getpid()) + ".wav");
        replay::write_wav(temp_wav, *job.main->take.audio);
        audio = temp_wav;
    }
    double duration = job.main->duration_s();
    if (audio) {
        Audio a = replay::read_wav(*audio);
        if (a.duration_s() > 0) duration = a.duration_s();
        sum.audio = *audio;
        sum.audio_s = a.duration_s();
    }
    const auto frames = std::max<std::int64_t>(1, static_cast<std::int64_t>(std::ceil(duration * job.fps - 1e-6)));
    sum.frames = frames;
    sum.duration_s = static_cast<double>(frames) / job.fps;

    const bool side = job.side != nullptr;
    const int w = side ? job.width / 2 : job.width;
    viewer::OffscreenRenderer renderer(w, job.height);
    sum.gl_renderer = renderer.gl_renderer();
    Track a, b;
    a.in = job.main;
    a.face = job.main_face;
    if (!job.main->cache) a.builder = std::make_unique<ViewStateBuilder>(job.main->take.layout, job.main_face);
    if (side) {
        b.in = job.side;
        b.face = job.side_face;
        if (!job.side->cache) b.builder = std::make_unique<ViewStateBuilder>(job.side->take.layout, job.side_face);
    }
    viewer::RenderOptions ro;
    ro.triangulation = false;
    ro.head_axes = false;
    auto options_for = [&](const Track& t) {
        viewer::RenderOptions o = ro;
        if (t.in->cache) {  // a point cache is a mesh and nothing else
            o.markers = false;
            o.triangulation = false;
            return o;
        }
        o.markers = job.markers || !t.face;  // a markers-only input always shows its markers
        o.triangulation = !t.face && job.markers;
        return o;
    };

    const bool png = is_png_sequence(job.out);
    FILE* pipe = nullptr;
    if (png) {
        fs::create_directories(job.out);
    } else {
        if (job.out.has_parent_path()) fs::create_directories(job.out.parent_path());
        std::ostringstream cmd;
        cmd << "ffmpeg -hide_banner -loglevel error -y -f rawvideo -pix_fmt rgb24 -s " << job.width << "x" << job.height
            << " -framerate " << job.fps << " -i -";
        if (audio) cmd << " -i " << shell_quote(audio->string()) << " -c:a aac -b:a 128k";
        cmd << " -c:v libx264 -preset veryfast -crf 20 -pix_fmt yuv420p -movflags +faststart "
            << shell_quote(job.out.string());
        pipe = ::popen(cmd.str().c_str(), "w");
        if (!pipe) throw IoError(job.out, "cannot start ffmpeg (is it installed?)");
    }
    viewer::Image left, right, frame;
    frame.width = job.width;
    frame.height = job.height;
    frame.rgb.resize(static_cast<size_t>(job.width) * job.height * 3);
    Progress progress("render", frames);
    bool failed = false;
    for (std::int64_t k = 0; k < frames && !failed; ++k) {
        const double t = static_cast<double>(k) / job.fps;
        auto sa = a.state_at(t);
        renderer.render(*sa, a.camera, options_for(a), left);
        if (side) {
            auto sb = b.state_at(t);
            renderer.render(*sb, b.camera, options_for(b), right);
            const size_t half = static_cast<size_t>(w) * 3;
            for (int y = 0; y < job.height; ++y) {
                std::memcpy(&frame.rgb[static_cast<size_t>(y) * job.width * 3], &left.rgb[y * half], half);
                std::memcpy(&frame.rgb[static_cast<size_t>(y) * job.width * 3 + half], &right.rgb[y * half], half);
            }
        }
        const viewer::Image& img = side ? frame : left;
        if (png) {
            char name[32];
            std::snprintf(name, sizeof name, "frame_%06lld.png", static_cast<long long>(k + 1));
            viewer::write_png(job.out / name, img);
        } else if (std::fwrite(img.rgb.data(), 1, img.rgb.size(), pipe) != img.rgb.size()) {
            failed = true;
        }
        progress.update(k + 1);
    }
    progress.finish();
    if (pipe) {
        int rc = ::pclose(pipe);
        if (failed || rc != 0) {
            if (!temp_wav.empty()) fs::remove(temp_wav);
            throw IoError(job.out, "ffmpeg failed to write the video (exit " + std::to_string(rc) + ")");
        }
    }
    if (!temp_wav.empty()) {
        std::error_code ec;
        fs::remove(temp_wav, ec);
        sum.audio.reset();
        sum.audio = job.main->audio;  // the muxed audio came from the take itself
    }
    return sum;
}

}  // namespace mofrag::app
