#pragma once
// The reference video's frame-time table, TAKE.video.json beside TAKE.c3d:
//   {"version": 1, "video": "TAKE.mp4", "source": "/dev/video0", "format": "MJPEG 1280x720 @ 30 fps",
//    "width": 1280, "height": 720, "fps_nominal": 30, "frames_captured": N, "frames_written": M,
//    "frames_dropped": D, "mocap_rate_hz": 120, "mocap_first_frame": 1,
//    "frames": [[video_frame, time_s, mocap_frame], ...]}
// video: file name relative to the table's folder; time_s: seconds after the take's first
// mocap frame; mocap_frame: the take's frame number shown at that instant.
#include <filesystem>

#include "core/video_table.h"

namespace mofrag::replay {

/// Reads a frame-time table; `video` comes back resolved against the table's folder.
/// Strict: every field present with its type, version 1, at least one row, rows rising in
/// video_frame (each < frames_written), time_s and mocap_frame never falling. Throws IoError
/// (cannot open) or FormatError (one line: the field or row and what is wrong).
VideoTable read_video_table(const std::filesystem::path& path);

/// Writes `table` in the same format; `video` is written relative to `path`'s folder when it
/// lies inside it, else as an absolute path. Throws IoError.
void write_video_table(const std::filesystem::path& path, const VideoTable& table);

/// TAKE.video.json for TAKE.c3d (any extension), in the take's folder.
std::filesystem::path video_table_path_for(const std::filesystem::path& take);

}  // namespace mofrag::replay
