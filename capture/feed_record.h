#pragma once
// The recording session behind `mofrag record` (and, recording nothing, `mofrag monitor`): a
// ViconClient feeding a Recorder (C3D) and, optionally, a raw session log, until a frame
// count, a time limit, an idle spell, the end of the feed or SIGINT / SIGTERM. Also the
// conversion of a session log back to C3D.
#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "capture/feed_monitor.h"
#include "capture/recorder.h"
#include "capture/session_log.h"
#include "capture/vicon_client.h"
#include "capture/vicon_server.h"
#include "core/take_command.h"

namespace mofrag::capture {

/// What to record and when to stop.
struct FeedRecordOptions {
    ClientOptions client;              ///< where from (session_log and log are set here)
    std::filesystem::path out;         ///< C3D file to write; empty: none (the feed is only watched)
    std::filesystem::path raw;         ///< raw session log (.mfl); empty: none
    std::string feed;                  ///< feed address written into the raw log's header
    std::int64_t frames = 0;           ///< stop after this many frames (0: no limit)
    double seconds = 0;                ///< stop after this long, s (0: no limit)
    double idle_s = 0;                 ///< stop when no frame came for this long, s (0: never)
    bool progress = false;             ///< a live status line on stderr
    std::string command = "record";    ///< the subcommand, in the one-line error of a feed never reached
    /// Called on the recording thread when the first frame is taken, before it is written,
    /// with its receive time (s, on client.clock): where a companion recording (a reference
    /// video on the same clock) starts. An exception from it ends the recording and is
    /// rethrown by record_feed after the C3D is closed.
    std::function<void(double first_receive_s)> on_first_frame;
    /// Called on the recording thread once no more frames are received (a stop condition was
    /// met), before the frames still queued are written: where a companion recording stops.
    std::function<void()> on_end;
    /// Polled on the recording thread once a loop (each frame received, each next() timeout),
    /// never blocking: commands from a pedal (hardware::trigger_commands). start (or toggle
    /// while waiting) begins the take at the next frame, stop (or toggle while recording) ends
    /// it like a stop condition (recording_after), mark puts a C3D event "Mark" at the newest
    /// frame written (Recorder::mark). Anything else is ignored. Empty: no commands.
    std::function<std::vector<TakeCommand>()> commands;
    /// Frames are not recorded until a start or toggle command (they are received and
    /// dropped); `frames` and `seconds` then count from the take's first frame.
    bool wait_for_start = false;
    bool valid(std::string* why) const;
};

/// How a recording went.
struct FeedRecordSummary {
    FeedSummary feed;                  ///< what the client saw
    RecorderStats file;                ///< what went into the C3D
    /// Receive time of the take's first frame (C3D frame file.first_frame), s on
    /// options.client.clock; std::nullopt if no frame came.
    std::optional<double> first_receive_s;
    /// When the take's first frame happened on that clock, s (capture::FirstFrameTime: its
    /// receive time less the least delay seen in the take's first second). std::nullopt if no
    /// frame came.
    std::optional<double> first_frame_time_s;
    bool started = true;               ///< false: wait_for_start and no start came
    bool stopped_by_command = false;   ///< a stop or toggle command ended the take
    std::int64_t marks = 0;            ///< mark commands written as C3D events
    /// Frames received but never recorded because the recording fell behind and the client's
    /// queue (client.queue_frames) was full: the oldest queued were dropped
    /// (ClientStats::queue_overflows). They are in the C3D as gap frames (occluded).
    std::int64_t frames_lost = 0;
    bool raw = false;                  ///< a raw log was written
    std::uint64_t raw_records = 0;
    std::uint64_t raw_failures = 0;    ///< records that could not be written (the log stops there)
    std::string raw_error;             ///< why the first one failed ("" if none)
};

/// Records until a stop condition. Both outputs are checked and locked before connecting
/// (IoError with the path and why). A feed that cannot be reached (client.feed_timeout_s,
/// ViconClient::failure) throws Error "record: cannot reach the feed HOST:PORT: why". A raw-log write failure stops the recording at once: the C3D is
/// finalised, the summary says so (raw_failures > 0). Throws IoError, UsageError.
FeedRecordSummary record_feed(const FeedRecordOptions& options);

/// The warning for frames a recording lost to a full queue ("" when none were lost):
/// "N frames lost: the recording fell behind the feed (queue of Q frames full)".
std::string lost_frames_warning(std::int64_t frames_lost, int queue_frames);

/// What converting a session log gave.
struct SessionConvertSummary {
    RecorderStats file;
    std::int64_t malformed_packets = 0;  ///< logged packets that did not decode (skipped)
    int markers = 0;
    double rate_hz = 0;
};

/// The frame packets of a session (ObjectEnums and ping echoes left out) with their receive
/// times; packets that do not decode are counted in *malformed and skipped.
std::vector<TimedPacket> session_frame_packets(const SessionLog& log, std::int64_t* malformed);

/// Writes the frames of a session log to a C3D take as `record` would have: gaps occluded,
/// a numbering restart after a Connected record starts a new segment. Throws IoError,
/// FormatError (no frame packets).
SessionConvertSummary convert_session_log(const SessionLog& log, const std::filesystem::path& out,
                                          const std::string& name);

}  // namespace mofrag::capture
