#pragma once
// A puppet on a live feed: the feed → the live path's cleaning chain (stabilised on the
// binding's jig, head space = mesh space) → the blendshape solve → every output (Live Link
// Face, OSC), frame by frame on one thread, as `mofrag puppet` runs it.
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "bind/binding_file.h"
#include "core/arkit.h"
#include "deform/face_binding.h"
#include "live/solve_sink.h"
#include "solve/rig.h"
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

/// What a puppet solves on: a binding onto a rig's neutral, the rig, and the solver settings
/// with the head axes of the binding's up axis.
struct PuppetRig {
    bind::Binding binding;                             ///< as read
    std::shared_ptr<const deform::FaceBinding> face;   ///< the binding as a face (jig at rest in mesh space)
    std::shared_ptr<const solve::Rig> rig;             ///< mm
    solve::SolverOptions options;
};

/// Reads BINDING.json and the rig folder. Throws UsageError (bad options), FormatError /
/// IoError (binding, rig).
PuppetRig load_puppet_rig(const std::filesystem::path& binding, const std::filesystem::path& rig,
                          const solve::SolverOptions& options);

/// The puppet as a sink of any live engine whose face is `rig.face` (`puppet`, the monitor's
/// `view --feed`): every frame solved and sent to every output (not owned), on the engine's
/// thread.
std::unique_ptr<SolveSink> puppet_sink(const PuppetRig& rig, std::vector<stream::FaceOutput*> outputs);

/// Runs the puppet. Throws UsageError (bad options), Error naming host, port and reason (no
/// feed within feed_timeout_s: connection refused, unknown host, timed out), FormatError /
/// IoError (binding, rig), and a binding whose markers the feed lacks.
PuppetSummary run_puppet(const PuppetJob& job);

}  // namespace mofrag::live
