#include "core/video_table.h"

#include <algorithm>

namespace mofrag {

std::ptrdiff_t VideoTable::row_for_mocap_frame(std::int64_t mocap_frame) const {
    if (frames.empty()) return -1;
    // First row past the frame; the one before it is the last shown at or before it.
    const auto it = std::upper_bound(frames.begin(), frames.end(), mocap_frame,
                                     [](std::int64_t f, const VideoFrameTime& r) { return f < r.mocap_frame; });
    return it == frames.begin() ? 0 : (it - frames.begin()) - 1;
}

std::int64_t VideoTable::video_frame_for(std::int64_t mocap_frame) const {
    const std::ptrdiff_t row = row_for_mocap_frame(mocap_frame);
    return row < 0 ? -1 : frames[static_cast<size_t>(row)].video_frame;
}

}  // namespace mofrag
