#pragma once
// Reference video of the capture stage: a camera (V4L2) or a video file played as one, a
// recorder that encodes the frames to a file on a thread of its own, and the frame-time table
// that ties each video frame to the mocap take it was recorded with.
//
//   SteadyClock clock;                                            // the take's time base too
//   auto source = open_video_source("/dev/video0", clock);        // or "rehearsal.mp4"
//   VideoRecorder recorder(*source, "take.mp4");                  // opens the encoder
//   recorder.start();  …  recorder.stop();                        // with the take's first / last frame
//   write_frame_table("take.video.json", recorder.result(), timeline);
//   VideoTable table = replay::read_video_table("take.video.json");
//
// Every frame carries its capture time on the clock the source was opened with (a camera's
// driver time stamp when it has one, else the time it was dequeued; a file's frames are stamped
// when they are delivered), so video and markers share one time base.
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "core/clock.h"
#include "core/video_table.h"

namespace mofrag::hardware {

/// What to ask a camera for; 0 = the camera's own (its current size, its current rate).
struct VideoMode {
    int width = 0, height = 0;  ///< pixels
    double fps = 0;             ///< frames per second
};

/// `--video-size`: "WxH@FPS", "WxH" or "@FPS" (e.g. "1280x720@30"). Throws UsageError.
VideoMode parse_video_mode(std::string_view spec);

/// One frame as delivered.
struct VideoFrame {
    std::vector<std::uint8_t> bgr;  ///< height × width × 3 bytes, rows top to bottom, B G R
    int width = 0, height = 0;      ///< pixels
    double time_s = 0;              ///< capture time, s on the source's clock
    std::int64_t sequence = 0;      ///< the source's frame counter (a gap = frames it lost)
};

/// What a source delivers.
struct VideoSourceInfo {
    std::string source;             ///< "/dev/video0" or the file's path
    std::string format;             ///< the negotiated format in one line
    int width = 0, height = 0;      ///< pixels
    double fps = 0;                 ///< nominal frame rate, Hz
    bool device_timestamps = false; ///< times are the driver's capture time stamps (else delivery times)
};

/// A camera or something that behaves like one. Used from one thread at a time.
class VideoSource {
public:
    virtual ~VideoSource() = default;
    virtual const VideoSourceInfo& info() const = 0;
    /// Starts the stream: frames are captured from now on. Throws IoError (a busy camera).
    virtual void start() = 0;
    /// Waits up to timeout_s (s) for the next frame and fills *out (its buffer is reused);
    /// false on timeout or once finished(). Never throws.
    virtual bool next(VideoFrame* out, double timeout_s) = 0;
    /// Stops the stream. Safe to call twice.
    virtual void stop() = 0;
    /// True once no frame will come: a file's end, or a camera that failed (see error()).
    virtual bool finished() const = 0;
    /// Frames the source itself lost: sequence gaps of a camera, undecodable frames, frames of
    /// a file whose time passed while nobody asked for one.
    virtual std::int64_t lost() const = 0;
    /// Why the source stopped delivering ("" if it did not fail).
    virtual std::string error() const = 0;
};

/// Opens a V4L2 camera (through libv4l2) and negotiates its format: MJPEG if offered, else
/// YUYV, at `mode`'s size and rate (the camera's own where 0); memory-mapped streaming. Frames
/// are decoded to BGR. Throws IoError, one line naming the device and why: no such device,
/// permission denied (with the group and udev rule to add), busy, not a video capture device,
/// no supported format, size or rate not offered.
std::unique_ptr<VideoSource> open_camera(const std::string& device, const Clock& clock, const VideoMode& mode = {});

/// A video file (anything OpenCV's FFmpeg backend reads) played as a camera: its frames are
/// delivered at the file's frame rate on `clock` from start() (after a stop, a start goes on from
/// the next frame), each stamped with the clock time
/// it was delivered; frames whose time passed while nobody asked are skipped and counted as
/// lost, as a camera would. Throws IoError: missing, unreadable, not a video, no frames.
std::unique_ptr<VideoSource> open_video_file(const std::filesystem::path& path, const Clock& clock);

/// `--video SOURCE`: a path under /dev/ is a camera, anything else a video file (which takes no
/// mode: UsageError if one is given).
std::unique_ptr<VideoSource> open_video_source(const std::string& spec, const Clock& clock, const VideoMode& mode = {});

/// Recorder settings.
struct VideoRecorderOptions {
    int queue_frames = 32;  ///< frames waiting for the encoder; more are dropped (counted)
    /// Called on the encoder thread before each frame is written, with the number written so
    /// far (tests slow or hold the encoder with it).
    std::function<void(std::int64_t written)> before_write;
    /// Called on the capture thread with each frame captured, before it is queued (a live
    /// view). Must be quick; what it throws is ignored.
    std::function<void(const VideoFrame& frame)> on_frame;
    bool valid(std::string* why) const;
};

/// What a recording gave.
struct VideoRecordResult {
    std::filesystem::path file;      ///< the video written (empty if no frame was)
    VideoSourceInfo source;
    std::string encoder;             ///< "mp4v (MPEG-4 Part 2) in MP4" or the fallback's name
    double fps = 0;                  ///< the rate the file plays at, Hz
    std::int64_t frames_captured = 0;  ///< frames the source delivered
    std::int64_t frames_written = 0;   ///< frames in the file
    std::int64_t frames_dropped = 0;   ///< captured but not written: the encoder was behind
    std::int64_t frames_lost = 0;      ///< lost by the source before capture (VideoSource::lost)
    std::vector<double> times_s;     ///< capture time of each written frame, s on the source's clock, file order
    std::string error;               ///< why the source stopped early ("" if it did not)
};

/// Counters while recording.
struct VideoRecordProgress {
    std::int64_t frames_captured = 0, frames_written = 0, frames_dropped = 0;
    bool capture_ended = false;  ///< the capture thread is done (source finished, or stopped)
};

/// Records a source to a video file: a capture thread pulls frames from the source, an encoder
/// thread writes them with OpenCV's VideoWriter; between them a bounded queue. When the
/// encoder falls behind (a slow disk) frames are dropped and counted: neither the capture
/// thread nor the caller ever waits for the encoder.
class VideoRecorder {
public:
    /// Opens the encoder for `path` (NAME.mp4, 'mp4v'); if MP4 cannot be written there, NAME.avi
    /// with Motion JPEG, and note() says so. Throws IoError if neither opens, UsageError (options).
    VideoRecorder(VideoSource& source, const std::filesystem::path& path, VideoRecorderOptions options = {});
    ~VideoRecorder();  ///< stops
    VideoRecorder(const VideoRecorder&) = delete;
    VideoRecorder& operator=(const VideoRecorder&) = delete;

    /// Starts the source and both threads. Throws IoError (the source would not start).
    void start();
    /// Stops capturing, lets the encoder write what is queued, closes the file. Safe to call
    /// twice; never throws. A recording that wrote no frame leaves no file.
    void stop();
    /// The result; complete after stop().
    VideoRecordResult result() const;
    /// The counters now (any thread).
    VideoRecordProgress progress() const;
    /// The file being written (NAME.mp4, or NAME.avi after a fallback).
    const std::filesystem::path& file() const;
    /// "" or the line saying why the fallback was taken.
    const std::string& note() const;

private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

/// The take's mocap timeline, on the same clock as the video.
struct MocapTimeline {
    double first_frame_time_s = 0;  ///< clock time of the take's first mocap frame, s
    double rate_hz = 0;             ///< the take's frame rate, Hz (> 0)
    std::int64_t first_frame = 1;   ///< C3D frame number of the first frame
    std::int64_t frame_count = 0;   ///< frames in the take (> 0)
};

/// The table of a recording against a take (core/video_table.h; the file is read and written
/// by replay/video_table.h): time_s = frame time − first_frame_time_s, mocap_frame =
/// first_frame + round(time_s × rate_hz), clamped to the take; `video` is the recording's
/// file, `table` the table's path. Throws UsageError for a timeline without frames or rate,
/// or a recording without frames.
VideoTable frame_table(const VideoRecordResult& video, const MocapTimeline& mocap,
                       const std::filesystem::path& table_path);
/// frame_table + replay::write_video_table (the video named relative to the table's folder).
/// Throws UsageError (as frame_table), IoError.
void write_frame_table(const std::filesystem::path& path, const VideoRecordResult& video, const MocapTimeline& mocap);

}  // namespace mofrag::hardware
