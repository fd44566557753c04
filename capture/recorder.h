#pragma once
// Records a live MarkerFrame stream to C3D as it arrives: frames land at their frame number,
// frames never received become occluded frames (gaps), repeated or older frames are skipped.
// A source that restarts its numbering (a restarted server) starts a new segment: its frames
// follow on in the file after occluded frames covering the outage at the file's rate.
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "core/marker_frame.h"
#include "core/marker_layout.h"
#include "core/take.h"
#include "replay/c3d.h"
#include "replay/output_lock.h"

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
    std::int64_t segments = 0;     ///< runs of source numbering in the file (1 + restarts)
    std::int64_t outage_frames = 0;  ///< occluded frames written for outages between segments
    double outage_s = 0;           ///< receive-time length of those outages, s
    std::int64_t first_frame = 0;  ///< C3D frame number of the file's first frame (0: no file yet)
    double rate_hz = 0;            ///< the file's frame rate, Hz (0: no file yet)
};

/// Throws IoError (path and why: missing folder, not a folder, permission, read-only) unless
/// `path` can be created or overwritten as a file. Leaves no file behind that was not there.
void check_output_writable(const std::filesystem::path& path);

/// Appends frames to a streaming C3D writer. Not thread-safe: use from one thread.
class Recorder {
public:
    /// Checks that `path` is writable (check_output_writable) and takes it for this process
    /// (replay::OutputLock: another mofrag process writing it makes this throw IoError, before
    /// anything is written); the file itself is created at the first frame. The lock is held
    /// until close() (or destruction). Throws IoError, UsageError (options).
    Recorder(std::filesystem::path path, RecorderOptions options = {});
    /// Opens the file on the first frame: `layout` and `rate_hz` (> 0) fix the C3D's labels
    /// and rate; the first frame's number becomes the C3D first frame. `new_segment`: the
    /// source restarted its numbering (ViconClient::restarted()): the frame goes after the
    /// last one written plus round(outage × rate) − 1 occluded frames, outage being the
    /// receive-time step (frame.receive_time_s, s) since the last frame. A `layout` that grew
    /// (markers appended) adds them to the file (C3dStreamWriter::widen), occluded before they
    /// appeared: no marker of the feed is dropped. Throws IoError.
    void append(const MarkerFrame& frame, const MarkerLayout& layout, double rate_hz, bool new_segment = false);
    /// Flushes if flush_every_s passed since the last flush (call on idle timeouts too).
    void tick(double now_s);
    /// Flushes and finalises the file. Safe to call twice. With marks, the file is then
    /// rewritten once with them as C3D events (through a temporary file renamed over it).
    void close();
    /// A mark at the newest frame written (a pedal, a key): on close() a C3D event `label`
    /// ("Mark", context "General") at that frame's time in the file. Ignored before the first
    /// frame. Returns the event's time in the file, s (-1 if ignored).
    double mark(const std::string& label = "Mark", const std::string& description = "marked during the take");
    /// The marks so far.
    const std::vector<Event>& marks() const { return marks_; }
    bool is_open() const { return writer_.is_open(); }
    const RecorderStats& stats() const { return stats_; }

private:
    std::filesystem::path path_;
    RecorderOptions options_;
    replay::OutputLock lock_;  // declared before writer_: released after the file is closed
    replay::C3dStreamWriter writer_;
    RecorderStats stats_;
    int markers_ = 0;
    double rate_hz_ = 0;
    std::int64_t offset_ = 0;      // file frame number − source frame number (this segment)
    std::int64_t next_index_ = 0;  // next file frame number
    double last_receive_s_ = 0;
    double last_flush_s_ = -1;
    MarkerFrame scratch_;
    std::vector<Event> marks_;
};

}  // namespace mofrag::capture
