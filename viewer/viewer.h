#pragma once
#include <atomic>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>

#include "core/video_table.h"
#include "viewer/renderer.h"
#include "viewer/video_panel.h"
#include "viewer/view_state.h"

namespace mofrag::viewer {

/// Window and scripted behaviour of the monitor.
struct ViewerOptions {
    int width = 1280;            ///< initial window size, pixels
    int height = 800;
    std::string title = "mofrag view";
    bool vsync = false;          ///< off: draw as fast as the renderer allows (fps is measured)
    RenderOptions render;        ///< initial toggles
    UpAxis up_axis = UpAxis::Auto;  ///< display-space up for the camera (rule: Camera::framing)
    /// Scripted checks: counts are UI frames drawn since the first view state arrived.
    std::filesystem::path screenshot;      ///< write the whole window (panels included) as PNG…
    std::int64_t screenshot_after_frames = 0;  ///< …after this many frames (then close unless keep_open)
    std::int64_t record_after_frames = -1;     ///< press the record button after N frames (-1: never)
    std::int64_t exit_after_frames = -1;       ///< close after N frames (-1: never)
    std::int64_t resize_after_frames = -1;     ///< resize the window to resize_to after N frames (test hook)
    int resize_width = 640, resize_height = 480;
    int select_marker = -1;      ///< marker row selected at start (strip chart, highlight); -1 = first occluded seen
    bool keep_open = false;      ///< stay open after the screenshot
    double first_state_timeout_s = 20;  ///< give up (exception) if no view state arrives in time; 0 = wait forever
    /// Reference video shown in step with the states' frame numbers (null: no panel). The
    /// screenshot waits (up to 60 s) until the panel shows the frame its table gives.
    std::shared_ptr<const VideoTable> reference_video;
    /// A live camera shown in the same panel instead (the monitor on a live feed); null: none.
    /// The screenshot waits (up to 60 s) for its first frame.
    std::shared_ptr<LiveVideo> live_video;
    bool valid(std::string* why) const;
};

/// What happened while the window was open.
struct ViewerSummary {
    std::int64_t ui_frames = 0;        ///< frames drawn
    std::int64_t states_seen = 0;      ///< distinct view states drawn (≤ published)
    double seconds = 0;                ///< wall time from first state to close
    double ui_fps = 0;                 ///< ui_frames / seconds
    double state_fps = 0;              ///< states_seen / seconds
    int width = 0, height = 0;         ///< final framebuffer size
    std::string gl_renderer;           ///< GL_RENDERER
    /// Mean wall time per UI frame, ms, by phase: mesh upload (positions, normals), the rest
    /// of the scene's GL calls, building the panels, and drawing them + swapping buffers
    /// (with a software renderer most rasterising happens in the last).
    double upload_ms = 0, scene_ms = 0, panels_ms = 0, swap_ms = 0;
    bool screenshot_written = false;
    bool record_pressed = false;
    VideoPanelSummary reference_video;  ///< the reference video panel at the last frame
};

/// The capture monitor window: GLFW + OpenGL 3.3 core + Dear ImGui. Producers on any thread
/// call publish(); run() on the main thread redraws from the newest state and never waits
/// for a producer (nor the other way round).
class Viewer {
public:
    /// Opens the window (hidden until run()). Throws mofrag::Error with one line if there is
    /// no display or no OpenGL 3.3 driver.
    explicit Viewer(const ViewerOptions& options);
    ~Viewer();
    Viewer(const Viewer&) = delete;
    Viewer& operator=(const Viewer&) = delete;

    /// Hands over the newest state (any thread, lock-free for the caller in practice; never blocks on the UI).
    void publish(std::shared_ptr<const ViewState> state) noexcept;
    /// Runs the UI loop until the window is closed, close() is called or a scripted exit
    /// fires. `controller` receives the play / step / seek / record commands (may be null).
    ViewerSummary run(ViewController* controller);
    /// Asks run() to return (any thread).
    void close() noexcept;

private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

}  // namespace mofrag::viewer
