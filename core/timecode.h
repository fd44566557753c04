#pragma once
#include <cstdint>
#include <optional>
#include <string>

namespace mofrag {

/// SMPTE timecode standards (numbering is mofrag's own; wire formats map to it).
enum class TimecodeStandard { None, PAL, NTSC, NTSCDrop, Film, NTSCFilm, ATSC };

/// An SMPTE timecode with subframe, as carried by Vicon feeds and C3D TIMECODE parameters.
struct Timecode {
    int hours = 0, minutes = 0, seconds = 0, frames = 0;
    int subframe = 0;             ///< position within the timecode frame
    int subframes_per_frame = 1;  ///< capture frames per timecode frame (e.g. 4 at 120 Hz / 30 fps)
    TimecodeStandard standard = TimecodeStandard::None;
    std::uint32_t user_bits = 0;
    bool field_flag = false;

    bool operator==(const Timecode&) const = default;
    /// "HH:MM:SS:FF" (";" before FF for drop-frame) plus ".sub" when subframes_per_frame > 1.
    std::string to_string() const;
};

/// Nominal timecode frame rate of a standard (25, 29.97, 30, 24, 23.976, 30), 0 for None.
double timecode_rate(TimecodeStandard s);
/// Frames per second counted by the timecode digits (25, 30, 30, 24, 24, 30), 0 for None.
int timecode_fps(TimecodeStandard s);
/// Parses "HH:MM:SS:FF" or "HH:MM:SS;FF"; std::nullopt if malformed.
std::optional<Timecode> parse_timecode(const std::string& text, TimecodeStandard s);
/// The timecode `capture_frames` capture frames after `start`, for capture rate `capture_hz`.
/// Non-drop counting; drop-frame standards skip frame numbers 0,1 per minute except every 10th.
Timecode advance_timecode(const Timecode& start, std::int64_t capture_frames, double capture_hz);

}  // namespace mofrag
