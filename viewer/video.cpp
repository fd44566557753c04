#include <cmath>
#include <cstdio>
#include <cstring>
#include <sstream>
#include <unistd.h>

#include "viewer/video.h"
#include "core/error.h"
#include "core/progress.h"
#include "viewer/offscreen.h"
#include "viewer/video_frames.h"

namespace mofrag::viewer {

namespace fs = std::filesystem;

bool VideoJob::valid(std::string* why) const {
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

// One half of the video: its track and the camera fixed at its first state.
struct Half {
    StateTrack* track = nullptr;
    Camera camera;
    UpAxis up_axis = UpAxis::Auto;
    CameraView view = CameraView::Front;
    bool framed = false;
    std::shared_ptr<const ViewState> at(double t_s) {
        auto s = track->state_at(t_s);
        if (!framed && s) {
            camera = Camera::framing(*s, up_axis, view);
            framed = true;
        }
        return s;
    }
    RenderOptions options(bool markers) const {
        RenderOptions o;
        o.triangulation = false;
        o.head_axes = false;
        if (track->mesh_only()) {  // a point cache is a mesh and nothing else
            o.markers = false;
            return o;
        }
        o.markers = markers || !track->has_face();  // a markers-only input always shows its markers
        o.triangulation = !track->has_face() && markers;
        return o;
    }
};

FILE* open_ffmpeg(const VideoJob& job) {
    if (job.out.has_parent_path()) fs::create_directories(job.out.parent_path());
    std::ostringstream cmd;
    cmd << "ffmpeg -hide_banner -loglevel error -y -f rawvideo -pix_fmt rgb24 -s " << job.width << "x" << job.height
        << " -framerate " << job.fps << " -i -";
    if (job.audio) cmd << " -i " << shell_quote(job.audio->string()) << " -c:a aac -b:a 128k";
    cmd << " -c:v libx264 -preset veryfast -crf 20 -pix_fmt yuv420p -movflags +faststart " << shell_quote(job.out.string());
    FILE* pipe = ::popen(cmd.str().c_str(), "w");
    if (!pipe) throw IoError(job.out, "cannot start ffmpeg (is it installed?)");
    return pipe;
}

}  // namespace

VideoSummary render_video(const VideoJob& job) {
    std::string why;
    if (!job.valid(&why)) throw UsageError(why);
    if (!job.main || !(job.main->duration_s() > 0)) throw UsageError("render: the input has no frames");
    if (job.side && !(job.side->duration_s() > 0)) throw UsageError("render: the --side-by-side input has no frames");
    if (job.side && job.reference_video)
        throw UsageError("render: --side-by-side and --side-by-side-video both fill the right half; give one");
    std::unique_ptr<VideoFrameReader> reference;
    if (job.reference_video) {
        const VideoTable& table = *job.reference_video;
        if (table.frames.empty()) throw UsageError("render: the reference video's table has no frames");
        reference = std::make_unique<VideoFrameReader>(table.video);
        // A file shorter than its table fails here, before anything is written.
        Image probe;
        const std::int64_t last = table.frames.back().video_frame;
        if (!reference->read(last, probe, 64, 64))
            throw IoError(table.video, "frame " + std::to_string(last) + " (the last in " + table.table.filename().string() +
                                           ") cannot be decoded");
    }
    VideoSummary sum;
    sum.out = job.out;
    sum.fps = job.fps;
    // The audio decides the length when there is one (so the video matches it to a frame).
    const double duration = job.audio && job.audio_s > 0 ? job.audio_s : job.main->duration_s();
    const auto frames = std::max<std::int64_t>(1, static_cast<std::int64_t>(std::ceil(duration * job.fps - 1e-6)));
    sum.frames = frames;
    sum.duration_s = static_cast<double>(frames) / job.fps;

    const bool side = job.side != nullptr || reference != nullptr;
    const int w = side ? job.width / 2 : job.width;
    OffscreenRenderer renderer(w, job.height);
    sum.gl_renderer = renderer.gl_renderer();
    Half a, b;
    a.track = job.main;
    b.track = job.side;
    a.up_axis = b.up_axis = job.up_axis;
    a.view = b.view = job.camera;
    const bool png = is_png_sequence(job.out);
    FILE* pipe = nullptr;
    if (png) fs::create_directories(job.out);
    else pipe = open_ffmpeg(job);
    Image left, right, frame;
    frame.width = job.width;
    frame.height = job.height;
    frame.rgb.resize(static_cast<size_t>(job.width) * job.height * 3);
    Progress progress("render", frames);
    bool failed = false;
    std::int64_t right_frame = -1, bad_frame = -1;  // reference video frame in `right`; one that failed
    std::vector<fs::path> written;                  // PNGs, removed if the reference video fails
    for (std::int64_t k = 0; k < frames && !failed; ++k) {
        const double t = static_cast<double>(k) / job.fps;
        const std::shared_ptr<const ViewState> shown = a.at(t);
        renderer.render(*shown, a.camera, a.options(job.markers), left);
        if (reference) {
            const std::int64_t f = job.reference_video->video_frame_for(shown->frame_index);
            if (f != right_frame && !reference->read_letterboxed(f, w, job.height, right)) {
                bad_frame = f;
                failed = true;
                break;
            }
            right_frame = f;
        } else if (side) {
            renderer.render(*b.at(t), b.camera, b.options(job.markers), right);
        }
        if (side) {
            const size_t half = static_cast<size_t>(w) * 3;
            for (int y = 0; y < job.height; ++y) {
                std::memcpy(&frame.rgb[static_cast<size_t>(y) * job.width * 3], &left.rgb[y * half], half);
                std::memcpy(&frame.rgb[static_cast<size_t>(y) * job.width * 3 + half], &right.rgb[y * half], half);
            }
        }
        const Image& img = side ? frame : left;
        if (png) {
            char name[32];
            std::snprintf(name, sizeof name, "frame_%06lld.png", static_cast<long long>(k + 1));
            write_png(job.out / name, img);
            written.push_back(job.out / name);
        } else if (std::fwrite(img.rgb.data(), 1, img.rgb.size(), pipe) != img.rgb.size()) {
            failed = true;
        }
        progress.update(k + 1);
    }
    progress.finish();
    if (bad_frame >= 0) {
        if (pipe) ::pclose(pipe);
        std::error_code ec;
        if (pipe) fs::remove(job.out, ec);
        for (const fs::path& p : written) fs::remove(p, ec);
        throw IoError(job.reference_video->video,
                      "frame " + std::to_string(bad_frame) + " cannot be decoded; " + job.out.string() + " not written");
    }
    if (pipe) {
        const int rc = ::pclose(pipe);
        if (failed || rc != 0) throw IoError(job.out, "ffmpeg failed to write the video (exit " + std::to_string(rc) + ")");
    }
    return sum;
}

}  // namespace mofrag::viewer
