#pragma once
// Records a live MarkerFrame stream to C3D as it arrives: frames land at their frame number,
// frames never received become occluded frames (gaps), repeated or older frames are skipped.
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>

#include "core/marker_frame.h"
#include "core/marker_layout.h"
#include "replay/c3d.h"

namespace mofrag::capture {

/// Recorder settings.
struct RecorderOptions {
    double flush_every_s = 0.25;        ///< wall-clock interval between flushes to disk
    std::int64_t max_gap_frames = 1 << 20;  ///< longer gaps are not filled (logged, counted)
    bool valid(std::string* why) const;
};

/// Counters.
struct RecorderStats {
    std::int64_t frames = 0;       ///< frames in the file (received + gap frames)
    std::int64_t received = 0;     ///< frames written as received
    std::int64_t gap_frames = 0;   ///< occluded frames written for frame numbers never received
    std::int64_t skipped = 0;      ///< duplicate / older frames not written
    std::int64_t unfilled = 0;     ///< frames of gaps longer than max_gap_frames, not written
};

/// Appends frames to a streaming C3D writer. Not thread-safe: use from one thread.
class Recorder {
public:
    Recorder(std::filesystem::path path, RecorderOptions options = {});
    /// Opens the file on the first frame: `layout` and `rate_hz` (> 0) fix the C3D's labels
    /// and rate; the first frame's number becomes the C3D first frame. Throws IoError.
    void append(const MarkerFrame& frame, const MarkerLayout& layout, double rate_hz);
    /// Flushes if flush_every_s passed since the last flush (call on idle timeouts too).
    void tick(double now_s);
    /// Flushes and finalises the file. Safe to call twice.
    void close();
    bool is_open() const { return writer_.is_open(); }
    const RecorderStats& stats() const { return stats_; }

private:
    std::filesystem::path path_;
    RecorderOptions options_;
    replay::C3dStreamWriter writer_;
    RecorderStats stats_;
    int markers_ = 0;
    std::int64_t next_index_ = 0;
    double last_flush_s_ = -1;
    MarkerFrame scratch_;
};

}  // namespace mofrag::capture
