// The frame-time table (TAKE.video.json) of a recording: which mocap frame each video frame
// belongs to. The file itself is replay/video_table.h's.
#include <algorithm>
#include <cmath>

#include "core/error.h"
#include "hardware/video.h"
#include "replay/video_table.h"

namespace mofrag::hardware {

namespace fs = std::filesystem;

VideoTable frame_table(const VideoRecordResult& video, const MocapTimeline& mocap, const fs::path& table_path) {
    if (!(mocap.rate_hz > 0) || !std::isfinite(mocap.rate_hz) || mocap.frame_count <= 0)
        throw UsageError("a frame-time table needs a take with frames and a rate");
    if (video.file.empty() || video.frames_written == 0) throw UsageError("a frame-time table needs a video with frames");
    VideoTable t;
    t.table = table_path;
    t.video = video.file;
    t.source = video.source.source;
    t.format = video.source.format;
    t.width = video.source.width;
    t.height = video.source.height;
    t.fps_nominal = video.fps;
    t.frames_captured = video.frames_captured;
    t.frames_written = video.frames_written;
    t.frames_dropped = video.frames_dropped;
    t.mocap_rate_hz = mocap.rate_hz;
    t.mocap_first_frame = mocap.first_frame;
    t.frames.reserve(video.times_s.size());
    for (std::size_t k = 0; k < video.times_s.size(); ++k) {
        const double time_s = video.times_s[k] - mocap.first_frame_time_s;
        const double slot = std::round(time_s * mocap.rate_hz);
        const std::int64_t i = std::isfinite(slot) ? static_cast<std::int64_t>(
                                                         std::clamp(slot, 0.0, static_cast<double>(mocap.frame_count - 1)))
                                                   : 0;
        t.frames.push_back({static_cast<std::int64_t>(k), time_s, mocap.first_frame + i});
    }
    return t;
}

void write_frame_table(const fs::path& path, const VideoRecordResult& video, const MocapTimeline& mocap) {
    replay::write_video_table(path, frame_table(video, mocap, path));
}

}  // namespace mofrag::hardware
