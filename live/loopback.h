#pragma once
// A take served on a loopback Vicon feed and watched through the live path as a monitor
// would (feed client → engine → face → published states), without a window: what `demo`
// and the latency benchmark measure.
#include <memory>

#include "core/take.h"
#include "live/player.h"

namespace mofrag::live {

/// What a loopback run measured.
struct LoopbackReport {
    RunReport run;                ///< the engine's statistics (every frame)
    LatencySummary published;     ///< receive → published state, per published state
    std::int64_t states = 0;      ///< states published
    double build_ms = 0;          ///< mean time to build a published state (face included)
    std::string face_note;        ///< why no face was drawn ("" if it was)
};

/// Serves `take` (looped) on 127.0.0.1 at an ephemeral port and runs a feed Player on it for
/// `seconds` after the face is built. Throws mofrag::Error when no frame arrives.
LoopbackReport run_loopback(const Take& take, PlayerOptions options, double seconds);

}  // namespace mofrag::live
