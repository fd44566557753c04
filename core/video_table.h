#pragma once
// A reference video recorded beside a take, and which of its frames goes with which mocap
// frame (the frame-time table, TAKE.video.json; read by replay/video_table.h).
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace mofrag {

/// One row of the frame-time table: a frame of the video file and the instant it shows.
struct VideoFrameTime {
    std::int64_t video_frame = 0;  ///< frame of the video file, counted from 0
    double time_s = 0;             ///< seconds after the take's first mocap frame
    std::int64_t mocap_frame = 0;  ///< take frame number (as stored, first-frame based) shown at that instant
    bool operator==(const VideoFrameTime&) const = default;
};

/// A reference video and its frame-time table. Rows rise in video_frame; time_s and
/// mocap_frame never fall.
struct VideoTable {
    std::filesystem::path table;       ///< the table file ("" when built in memory)
    std::filesystem::path video;       ///< the video file: as written in the table, resolved against the table's folder
    std::string source;                ///< capture device ("/dev/video0")
    std::string format;                ///< one line ("MJPEG 1280x720 @ 30 fps")
    int width = 0, height = 0;         ///< video frame size, pixels
    double fps_nominal = 0;            ///< the camera's announced rate, frames/s
    std::int64_t frames_captured = 0;  ///< frames the camera delivered
    std::int64_t frames_written = 0;   ///< frames in the video file (= rows)
    std::int64_t frames_dropped = 0;   ///< frames lost on the way
    double mocap_rate_hz = 0;          ///< the take's frame rate, Hz
    std::int64_t mocap_first_frame = 1;  ///< the take's first frame number
    std::vector<VideoFrameTime> frames;  ///< one row per written frame

    /// Row of `frames` to show at take frame number `mocap_frame`: the last row whose
    /// mocap_frame ≤ it, else the first; -1 when the table has no rows.
    std::ptrdiff_t row_for_mocap_frame(std::int64_t mocap_frame) const;
    /// Video frame (0-based) of that row; -1 when the table has no rows.
    std::int64_t video_frame_for(std::int64_t mocap_frame) const;
};

}  // namespace mofrag
