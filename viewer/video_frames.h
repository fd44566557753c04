#pragma once
// Frames of a video file by index (OpenCV's VideoCapture, FFmpeg backend): the reference
// video beside a take.
#include <cstdint>
#include <filesystem>
#include <memory>

#include "viewer/offscreen.h"

namespace mofrag::viewer {

/// Reads a video's frames by index: the next frame is a sequential read, a short jump
/// forward skips frames, anything else seeks. Use from one thread.
class VideoFrameReader {
public:
    /// Opens `path` and decodes its first frame. Throws IoError (one line) when the file is
    /// missing, is not a video or has no decodable frame.
    explicit VideoFrameReader(const std::filesystem::path& path);
    ~VideoFrameReader();
    VideoFrameReader(const VideoFrameReader&) = delete;
    VideoFrameReader& operator=(const VideoFrameReader&) = delete;

    /// Frame `index` (0-based) as RGB in `out`, scaled down (never up, bilinear: for a
    /// monitor panel) to fit max_width × max_height pixels keeping its aspect (0 = no limit). False when the frame is past
    /// the end or cannot be decoded (`out` is then left as it was).
    bool read(std::int64_t index, Image& out, int max_width = 0, int max_height = 0);
    /// Frame `index` scaled to fit width × height (up or down, aspect kept; area-averaged
    /// when down) and centred on
    /// black bars: `out` is exactly width × height. False as read().
    bool read_letterboxed(std::int64_t index, int width, int height, Image& out);
    /// Frame size of the file, pixels.
    int width() const;
    int height() const;
    /// Frames in the file as its container says (may be an estimate; 0 if unknown).
    std::int64_t frame_count() const;
    const std::filesystem::path& path() const;

private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

}  // namespace mofrag::viewer
