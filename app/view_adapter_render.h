#pragma once
// Off-screen rendering of takes to MP4 (frames piped to the ffmpeg command-line tool, audio
// muxed) or to a PNG sequence, with the viewer's renderer.
#include <filesystem>
#include <optional>
#include <string>

#include "app/view_adapter.h"

namespace mofrag::app {

/// What to render.
struct RenderJob {
    const ViewInput* main = nullptr;      ///< required
    FaceDriver* main_face = nullptr;      ///< may be null (markers only)
    const ViewInput* side = nullptr;      ///< optional right-hand half (side by side)
    FaceDriver* side_face = nullptr;
    std::filesystem::path out;            ///< .mp4 (or any ffmpeg container), or a folder for PNGs
    std::optional<std::filesystem::path> audio;  ///< overrides the input's own audio
    double fps = 30;
    int width = 1280, height = 720;       ///< even, pixels
    bool markers = false;                 ///< overlay markers on the face
    bool valid(std::string* why) const;
};

/// What was written.
struct RenderSummary {
    std::filesystem::path out;
    std::int64_t frames = 0;
    double fps = 0;
    double duration_s = 0;   ///< frames / fps
    std::optional<std::filesystem::path> audio;  ///< muxed audio, if any
    double audio_s = 0;      ///< its duration
    std::string gl_renderer;
};

/// True if `out` names a PNG folder (trailing '/', an existing folder, or no extension).
bool is_png_sequence(const std::filesystem::path& out);

/// Renders the job; length = the audio's duration rounded up to whole frames (else the
/// take's). Throws UsageError / IoError / mofrag::Error (no display).
RenderSummary render_video(const RenderJob& job);

}  // namespace mofrag::app
