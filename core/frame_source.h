#pragma once
#include <optional>

#include "core/marker_frame.h"
#include "core/marker_layout.h"

namespace mofrag {

/// Anything that yields marker frames in order: a replayed take, a live feed, the actor.
/// Used by the online pipeline; implementations live in replay/, capture/ and sim/.
class FrameSource {
public:
    virtual ~FrameSource() = default;
    /// Layout of the frames this source yields (may grow for a feed: check each frame's size).
    virtual const MarkerLayout& layout() const = 0;
    /// Nominal frame rate, Hz (0 if unknown).
    virtual double rate_hz() const = 0;
    /// Next frame; std::nullopt at the end of the stream (or on timeout for a live feed:
    /// then `finished()` stays false).
    virtual std::optional<MarkerFrame> next() = 0;
    virtual bool finished() const = 0;
};

}  // namespace mofrag
