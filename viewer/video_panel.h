#pragma once
// The monitor's "Reference video" panel: the video recorded beside a take, shown in step
// with the take's frame through its frame-time table, or a live camera beside a live feed.
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "core/video_table.h"
#include "core/view_state.h"

namespace mofrag::viewer {

/// What the reference video panel showed at the last UI frame (for scripts and tests).
struct VideoPanelSummary {
    bool shown = false;              ///< the panel was drawn (a table was given)
    std::string status;              ///< one line when the video cannot be read ("" when it can)
    std::int64_t video_frame = -1;   ///< video frame (0-based) on screen; -1 before the first one decoded
    std::int64_t wanted_frame = -1;  ///< video frame the table gives for the take frame shown
    std::int64_t mocap_frame = -1;   ///< take frame number (as stored) shown with it
    /// The image on screen, framebuffer pixels from the window's top-left corner (0 × 0 if none).
    int x = 0, y = 0, width = 0, height = 0;
};

/// A live camera for the panel (the monitor on a feed): post() hands it each frame, from any
/// thread (the camera's capture thread); the panel shows the newest. Frames are scaled down to
/// the panel's size on the posting thread, so the UI thread only uploads them.
class LiveVideo {
public:
    /// source: what the panel names ("/dev/video0", "rehearsal.mp4"); format: one line.
    LiveVideo(std::string source, std::string format);
    ~LiveVideo();
    LiveVideo(const LiveVideo&) = delete;
    LiveVideo& operator=(const LiveVideo&) = delete;
    /// A frame: `bgr` holds height × width × 3 bytes, rows top to bottom, B G R; `sequence` is
    /// the camera's frame counter (a video file's frame index). Never throws.
    void post(const std::uint8_t* bgr, int width, int height, std::int64_t sequence) noexcept;
    /// Whether its frames are being recorded now (the panel says so). Any thread.
    void set_recording(bool on) noexcept;
    /// Frames posted so far.
    std::int64_t posted() const noexcept;

private:
    friend class VideoPanel;
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

/// Decodes the table's video on a thread of its own (sequential reads while the take plays,
/// a seek when it jumps) and draws the newest decoded frame as an OpenGL texture. The UI
/// thread never waits for the decoder. A video that cannot be read is one status line in the
/// panel and one warning on stderr.
class VideoPanel {
public:
    /// Starts the decoder. `table` must hold at least one row. `background`: the decoder runs
    /// below the UI's priority (the face before the video when the machine is busy); false
    /// when a screenshot must show the video's frame, however busy the machine.
    explicit VideoPanel(std::shared_ptr<const VideoTable> table, bool background = true);
    /// A live camera instead: the panel shows its newest frame, whatever the state's frame.
    /// summary().video_frame is the sequence number of the frame on screen.
    explicit VideoPanel(std::shared_ptr<LiveVideo> live);
    /// Stops the decoder; call with the GL context current (frees the texture).
    ~VideoPanel();
    VideoPanel(const VideoPanel&) = delete;
    VideoPanel& operator=(const VideoPanel&) = delete;

    /// Draws the panel for state `s` inside an ImGui frame: bottom left of a window of
    /// win_w × win_h screen units; fb_scale = framebuffer pixels per screen unit.
    void draw(const ViewState& s, int win_w, int win_h, float fb_scale);
    /// True when the image on screen is the frame the table gives for the last state drawn,
    /// or that frame (or the whole video) cannot be decoded: nothing more will come. Live:
    /// once a frame is on screen.
    bool in_step() const;
    VideoPanelSummary summary() const;

private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

}  // namespace mofrag::viewer
