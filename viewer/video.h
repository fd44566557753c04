#pragma once
// Off-screen rendering of state tracks to MP4 (frames piped to the ffmpeg command-line tool,
// audio muxed) or to a PNG sequence, with the viewer's renderer.
#include <filesystem>
#include <optional>
#include <string>

#include "core/video_table.h"
#include "core/view_state.h"
#include "viewer/renderer.h"

namespace mofrag::viewer {

/// What to render.
struct VideoJob {
    StateTrack* main = nullptr;           ///< required
    StateTrack* side = nullptr;           ///< optional right-hand half (side by side)
    /// Optional right-hand half instead of `side`: the reference video frame its table gives
    /// for the take frame shown on the left, scaled to fit and letterboxed.
    std::shared_ptr<const VideoTable> reference_video;
    std::filesystem::path out;            ///< .mp4 (or any ffmpeg container), or a folder for PNGs
    std::optional<std::filesystem::path> audio;  ///< WAV to mux (its length decides the video's)
    double audio_s = 0;                   ///< its duration, s (0: the main track's length)
    double fps = 30;
    int width = 1280, height = 720;       ///< even, pixels
    bool markers = false;                 ///< overlay markers on the face
    UpAxis up_axis = UpAxis::Auto;        ///< display-space up (rule: Camera::framing)
    CameraView camera = CameraView::Front;  ///< where the camera stands
    bool valid(std::string* why) const;
};

/// What was written.
struct VideoSummary {
    std::filesystem::path out;
    std::int64_t frames = 0;
    double fps = 0;
    double duration_s = 0;   ///< frames / fps
    std::string gl_renderer;
};

/// True if `out` names a PNG folder (trailing '/', an existing folder, or no extension).
bool is_png_sequence(const std::filesystem::path& out);

/// Renders the job; length = the audio's duration rounded up to whole frames (else the main
/// track's). Throws UsageError / IoError / mofrag::Error (no OpenGL). A reference video that
/// cannot be opened, or whose table's last frame cannot be decoded, fails before anything is
/// written; a frame that fails later removes what was written.
VideoSummary render_video(const VideoJob& job);

}  // namespace mofrag::viewer
