#pragma once
// Reference video beside takes: the one object `record`, `session` and the monitor's
// recordings use. The source opens up front (a camera that is missing or busy fails before
// anything is recorded); each take then records TAKE.mp4 from its first frame to its last and
// writes the frame-time table TAKE.video.json against the take's timeline.
//
//   SteadyClock clock;                                   // the feed's receive times too
//   ReferenceVideo video("/dev/video0", clock);          // throws one line: no such device, …
//   video.start("take.c3d");                             // at the take's first frame
//   …  video.stop();                                     // at its last
//   TakeVideo v = video.finish({first_frame_time_s, rate_hz, first_frame, frame_count});
//
// Used from one thread at a time (the one that runs the takes).
#include <atomic>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <thread>

#include "core/clock.h"
#include "hardware/video.h"

namespace mofrag::hardware {

/// What the video of one take gave.
struct TakeVideo {
    VideoRecordResult video;       ///< the recording; video.file is empty when no frame was written
    std::filesystem::path table;   ///< TAKE.video.json; empty when none was written
    /// Why the take has no video or lost part of it: the source failed or delivered no frame
    /// ("" when all is well). One line, without the "mofrag: " prefix.
    std::string problem;
};

class ReferenceVideo {
public:
    /// Opens `spec` now (open_video_source: /dev/videoN or a video file, at `mode`), frames
    /// stamped on `clock` (not owned; the clock the take's frames are received on). Throws
    /// IoError or UsageError, one line naming the source and why.
    ReferenceVideo(const std::string& spec, const Clock& clock, const VideoMode& mode = {},
                   VideoRecorderOptions options = {});
    /// A source already open.
    explicit ReferenceVideo(std::unique_ptr<VideoSource> source, VideoRecorderOptions options = {});
    ~ReferenceVideo();  ///< stops a recording in progress (its files are kept)
    ReferenceVideo(const ReferenceVideo&) = delete;
    ReferenceVideo& operator=(const ReferenceVideo&) = delete;

    const VideoSourceInfo& info() const;
    /// TAKE.mp4 and TAKE.video.json for TAKE.c3d (any extension), beside it.
    static std::filesystem::path video_path_for(const std::filesystem::path& take);
    static std::filesystem::path table_path_for(const std::filesystem::path& take);

    /// Starts recording the video of `take` (TAKE.c3d): TAKE.mp4 beside it, or TAKE.avi when
    /// MP4 cannot be written there (note() says so). A recording still going is stopped and
    /// its files removed first. Throws IoError (the encoder or the source would not start).
    void start(const std::filesystem::path& take);
    bool recording() const;
    /// Stops capturing: the take's last frame. Safe to call twice; never throws.
    void stop();
    /// After the take is written: stops if needed and writes TAKE.video.json mapping every
    /// video frame to the mocap frame nearest its time on `timeline` (the take's first frame's
    /// clock time, rate, first frame number, frame count). A take without frames
    /// (timeline.frame_count ≤ 0) or a video without frames keeps no video file and writes no
    /// table. Throws IoError (the table cannot be written; the video is removed then).
    TakeVideo finish(const MocapTimeline& timeline);
    /// Stops and removes what was written for the take (a take that was not kept).
    void discard() noexcept;
    /// "" or the line saying the last start fell back to AVI.
    const std::string& note() const;
    /// A live view from now on: `on_frame` gets every frame the source delivers, recording
    /// or not (between takes a thread of this object reads the source; during a take the
    /// recorder's capture thread does), on one of those threads at a time. Must be quick;
    /// what it throws is ignored. A source that will not start leaves the view without frames.
    void preview(std::function<void(const VideoFrame& frame)> on_frame);

private:
    void start_preview() noexcept;
    void stop_preview() noexcept;

    std::unique_ptr<VideoSource> source_;
    VideoRecorderOptions options_;
    std::unique_ptr<VideoRecorder> recorder_;
    std::optional<VideoRecordResult> stopped_;  ///< the recording's result once stopped
    std::filesystem::path take_;
    std::string note_;
    std::function<void(const VideoFrame&)> on_frame_;
    std::thread preview_thread_;
    std::atomic<bool> preview_stop_{false};
};

}  // namespace mofrag::hardware
