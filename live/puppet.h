#pragma once
// A puppet on a live feed: the feed → the live path's cleaning chain (stabilised on the
// binding's jig, head space = mesh space) → the blendshape solve → every output (Live Link
// Face, OSC), frame by frame on one thread, as `mofrag puppet` runs it.
#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "core/arkit.h"
#include "solve/solver.h"
#include "stream/play.h"
#include "stream/udp_out.h"

namespace mofrag::live {

/// What to run.
struct PuppetJob {
    std::string host;                    ///< the feed's host
    int port = 801;                      ///< and port
    std::filesystem::path binding;       ///< BINDING.json from `mofrag bind` onto the rig's neutral
    std::filesystem::path rig;           ///< rig folder (solve::read_rig)
    solve::SolverOptions options;        ///< `axes` is taken from the binding's up axis
    std::vector<stream::FaceOutput*> outputs;  ///< not owned; each frame is sent to every one
    double seconds = 0;                  ///< stop after this long on the feed (0: until it ends)
    std::int64_t max_frames = 0;         ///< stop after this many frames (0: no limit)
    double feed_timeout_s = 5;           ///< wait this long for the first frame
    std::function<bool()> stop;          ///< polled every frame; true ends the run
    std::function<void(const std::string&)> log;  ///< the feed client's notes
};

/// What a run did.
struct PuppetSummary {
    std::string feed;                    ///< "HOST:PORT"
    std::int64_t frames = 0;             ///< frames solved and sent
    std::int64_t invalid_frames = 0;     ///< of them, without a head pose or a usable fit
    double seconds = 0;                  ///< from the first frame to the end
    double feed_rate_hz = 0;
    double mean_solve_us = 0, max_solve_us = 0;
    /// Feed receive → every output sent, per frame.
    stream::LatencySummary latency;
    std::int64_t dropped = 0;            ///< frame numbers the feed skipped
    bool feed_ended = false;             ///< the served take ended (not stopped by seconds / stop)
    int markers = 0, active_shapes = 0;
};

/// Runs the puppet. Throws UsageError (bad options), Error naming host, port and reason (no
/// feed within feed_timeout_s: connection refused, unknown host, timed out), FormatError /
/// IoError (binding, rig), and a binding whose markers the feed lacks.
PuppetSummary run_puppet(const PuppetJob& job);

}  // namespace mofrag::live
