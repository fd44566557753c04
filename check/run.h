#pragma once
// One case through the live path exactly as a capture runs it: its source served by a real
// Vicon DataStream server (capture::ViconServer, with the case's faults) on 127.0.0.1 at an
// ephemeral port, received by the feed client over TCP, through the engine (cleaning chain
// and face) into the recording sinks.
#include <filesystem>
#include <string>

#include "check/suite.h"
#include "live/stats.h"

namespace mofrag::check {

/// How fast the source is served.
enum class Speed {
    Max,       ///< unpaced: the server sends every frame as soon as the client takes it (no sleeping)
    Realtime,  ///< at the source's own pace (a take's rate, a session log's recorded timing)
};
/// "max" / "realtime"; std::nullopt for anything else.
std::optional<Speed> speed_from_name(const std::string& name);

/// What a case produced, written into `dir`.
struct CaseOutputs {
    std::filesystem::path dir;
    std::filesystem::path markers;   ///< dir/markers.c3d: stabilised markers, head space, one row per frame number
    std::filesystem::path mesh;      ///< dir/face.pc2: the face per processed frame, mesh space ("" without a face)
    std::filesystem::path stats;     ///< dir/stats.json: to_json(RunReport) + check's own figures
    std::filesystem::path mesh_obj;  ///< dir/face.obj: the neutral mesh (to render the point cache)
    live::RunReport report;
    double process_p99_ms = 0;       ///< p99 of chain + face time per frame, ms
    double seconds = 0;              ///< wall time of the run, s (set-up included)
    double setup_seconds = 0;        ///< of which reading the source, the face and building the engine, s
    double stream_seconds = 0;       ///< of which the feed: first frame processed → last, s
    double rate_hz = 0;              ///< the feed's frame rate
    std::string face_note;           ///< why no face was driven ("" if it was, or none was asked for)
};

/// Runs `c` and writes its outputs into `dir` (created). Throws IoError / FormatError /
/// UsageError for a bad source or face, mofrag::Error when nothing arrives over the feed.
CaseOutputs run_case(const Case& c, Speed speed, const std::filesystem::path& dir);

}  // namespace mofrag::check
