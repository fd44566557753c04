#pragma once
// Frame numbers and ranges of a take. A take's frame numbers are the ones its file stores:
// row k (0-based) of a take is frame `take.first_frame + k` (C3D: the header's first frame;
// TRC: the Frame# column; generated takes start at 1, as C3D does). Every option that names a
// frame (--frames, --neutral-frame, --surface-frames) and every report uses these numbers.
#include <cstdint>
#include <optional>
#include <string>

#include "core/take.h"

namespace mofrag::replay {

/// An inclusive range of frame numbers; an open end (std::nullopt) runs to the take's end.
struct FrameRange {
    std::optional<std::int64_t> first;  ///< first frame number kept; none = the take's first
    std::optional<std::int64_t> last;   ///< last frame number kept; none = the take's last
    bool whole() const { return !first && !last; }
};

/// Parses "A:B", "A:" or ":B" (frame numbers >= 0, A <= B). Throws UsageError naming `option`,
/// e.g. "--frames: 'x:3' is not a frame range (expected A:B, A: or :B, frame numbers >= 0)".
FrameRange parse_frame_range(const std::string& text, const std::string& option = "--frames");

/// Row (0-based) of frame number `number` in `take`. Throws UsageError naming `option` when the
/// take has no such frame: "--neutral-frame 7 is outside the take (frames 101..140)".
std::int64_t frame_row(const Take& take, std::int64_t number, const std::string& option);

/// Frame number of row `row` of `take`.
inline std::int64_t frame_number(const Take& take, std::int64_t row) { return take.first_frame + row; }

/// "frames F..L" of `take` ("no frames" when empty), for messages.
std::string frame_span(const Take& take);

/// `take` cut to the frames of `range`: the frames keep their numbers (first_frame becomes
/// the range's first); events, phones and words (seconds from the first frame) are shifted and
/// those outside dropped or clipped; audio, analog samples and the start timecode follow.
/// The whole range returns the take unchanged. Throws UsageError naming `option` for an end
/// outside the take.
Take cut_take(Take take, const FrameRange& range, const std::string& option = "--frames");

}  // namespace mofrag::replay
