#include "core/timecode.h"

#include <cmath>
#include <cstdio>

namespace mofrag {

double timecode_rate(TimecodeStandard s) {
    switch (s) {
        case TimecodeStandard::PAL: return 25.0;
        case TimecodeStandard::NTSC: return 30000.0 / 1001.0;
        case TimecodeStandard::NTSCDrop: return 30000.0 / 1001.0;
        case TimecodeStandard::Film: return 24.0;
        case TimecodeStandard::NTSCFilm: return 24000.0 / 1001.0;
        case TimecodeStandard::ATSC: return 30.0;
        case TimecodeStandard::None: break;
    }
    return 0.0;
}

int timecode_fps(TimecodeStandard s) {
    switch (s) {
        case TimecodeStandard::PAL: return 25;
        case TimecodeStandard::NTSC:
        case TimecodeStandard::NTSCDrop:
        case TimecodeStandard::ATSC: return 30;
        case TimecodeStandard::Film:
        case TimecodeStandard::NTSCFilm: return 24;
        case TimecodeStandard::None: break;
    }
    return 0;
}

std::string Timecode::to_string() const {
    char buf[64];
    const char sep = standard == TimecodeStandard::NTSCDrop ? ';' : ':';
    if (subframes_per_frame > 1)
        std::snprintf(buf, sizeof buf, "%02d:%02d:%02d%c%02d.%d", hours, minutes, seconds, sep,
                      frames, subframe);
    else
        std::snprintf(buf, sizeof buf, "%02d:%02d:%02d%c%02d", hours, minutes, seconds, sep, frames);
    return buf;
}

std::optional<Timecode> parse_timecode(const std::string& text, TimecodeStandard s) {
    int h = 0, m = 0, sec = 0, f = 0;
    char c1 = 0, c2 = 0, c3 = 0;
    if (std::sscanf(text.c_str(), "%d%c%d%c%d%c%d", &h, &c1, &m, &c2, &sec, &c3, &f) != 7)
        return std::nullopt;
    if (c1 != ':' || c2 != ':' || (c3 != ':' && c3 != ';')) return std::nullopt;
    if (h < 0 || h > 23 || m < 0 || m > 59 || sec < 0 || sec > 59 || f < 0 || f > 59)
        return std::nullopt;
    Timecode tc;
    tc.hours = h, tc.minutes = m, tc.seconds = sec, tc.frames = f;
    tc.standard = s;
    return tc;
}

Timecode advance_timecode(const Timecode& start, std::int64_t capture_frames, double capture_hz) {
    Timecode tc = start;
    const int fps = timecode_fps(start.standard);
    if (fps <= 0 || capture_hz <= 0) return tc;
    const int spf = std::max(1, start.subframes_per_frame);
    // Total subframes since midnight, counted in capture frames.
    std::int64_t frames_total = ((static_cast<std::int64_t>(start.hours) * 60 + start.minutes) * 60 +
                                 start.seconds) * fps + start.frames;
    if (start.standard == TimecodeStandard::NTSCDrop) {
        // Convert the drop-frame label to a real frame count.
        const std::int64_t total_minutes = start.hours * 60 + start.minutes;
        frames_total -= 2 * (total_minutes - total_minutes / 10);
    }
    std::int64_t sub_total = frames_total * spf + start.subframe + capture_frames;
    if (sub_total < 0) sub_total = 0;
    std::int64_t f = sub_total / spf;
    tc.subframe = static_cast<int>(sub_total % spf);
    if (start.standard == TimecodeStandard::NTSCDrop) {
        // Frames per 10 minutes: 17982; per dropped minute: 1798.
        const std::int64_t d = f / 17982, mrem = f % 17982;
        f += 18 * d + (mrem > 1 ? 2 * ((mrem - 2) / 1798) : 0);
    }
    tc.frames = static_cast<int>(f % fps);
    std::int64_t s = f / fps;
    tc.seconds = static_cast<int>(s % 60);
    s /= 60;
    tc.minutes = static_cast<int>(s % 60);
    tc.hours = static_cast<int>((s / 60) % 24);
    return tc;
}

}  // namespace mofrag
