#include "replay/frame_range.h"

#include <algorithm>
#include <charconv>
#include <cmath>

#include "core/error.h"

namespace mofrag::replay {

namespace {

std::optional<std::int64_t> parse_end(const std::string& s, bool* ok) {
    if (s.empty()) return std::nullopt;
    std::int64_t v = 0;
    const auto [p, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
    *ok = *ok && ec == std::errc() && p == s.data() + s.size() && v >= 0;
    return v;
}

// Segments in seconds from the first frame, shifted by `t0` and kept inside [0, length].
template <class S>
std::vector<S> shifted(const std::vector<S>& in, double t0, double length) {
    std::vector<S> out;
    for (S s : in) {
        s.start_s -= t0;
        s.end_s -= t0;
        if (s.end_s <= 0 || s.start_s >= length) continue;
        s.start_s = std::max(0.0, s.start_s);
        s.end_s = std::min(length, s.end_s);
        out.push_back(s);
    }
    return out;
}

}  // namespace

FrameRange parse_frame_range(const std::string& text, const std::string& option) {
    const auto colon = text.find(':');
    bool ok = colon != std::string::npos && text.find(':', colon + 1) == std::string::npos;
    FrameRange r;
    if (ok) {
        r.first = parse_end(text.substr(0, colon), &ok);
        r.last = parse_end(text.substr(colon + 1), &ok);
        ok = ok && !r.whole();
    }
    if (!ok) throw UsageError(option + ": '" + text + "' is not a frame range (expected A:B, A: or :B, frame numbers >= 0)");
    if (r.first && r.last && *r.first > *r.last)
        throw UsageError(option + ": '" + text + "' is empty (its first frame is after its last)");
    return r;
}

std::string frame_span(const Take& take) {
    if (take.frames.empty()) return "no frames";
    return "frames " + std::to_string(take.first_frame) + ".." + std::to_string(frame_number(take, take.frame_count() - 1));
}

std::int64_t frame_row(const Take& take, std::int64_t number, const std::string& option) {
    const std::int64_t row = number - take.first_frame;
    if (row < 0 || row >= take.frame_count())
        throw UsageError(option + " " + std::to_string(number) + " is outside the take (" + frame_span(take) + ")");
    return row;
}

Take cut_take(Take take, const FrameRange& range, const std::string& option) {
    if (range.whole()) return take;
    const std::int64_t r0 = range.first ? frame_row(take, *range.first, option) : 0;
    const std::int64_t r1 = range.last ? frame_row(take, *range.last, option) : take.frame_count() - 1;
    take.frames.erase(take.frames.begin() + r1 + 1, take.frames.end());
    take.frames.erase(take.frames.begin(), take.frames.begin() + r0);
    take.first_frame += r0;
    const double rate = take.rate_hz;
    const double t0 = rate > 0 ? static_cast<double>(r0) / rate : 0.0;
    const double length = take.duration_s();
    if (take.start_timecode && rate > 0) take.start_timecode = advance_timecode(*take.start_timecode, r0, rate);
    take.phones = shifted(take.phones, t0, length);
    take.words = shifted(take.words, t0, length);
    std::vector<Event> events;
    for (Event e : take.events) {
        e.time_s -= t0;
        if (e.time_s >= 0 && e.time_s <= length) events.push_back(e);
    }
    take.events = std::move(events);
    if (take.audio && take.audio->channels > 0) {
        Audio& a = *take.audio;
        const auto frames = static_cast<std::int64_t>(a.samples.size()) / a.channels;
        const std::int64_t s0 = std::clamp<std::int64_t>(std::llround(t0 * a.sample_rate), 0, frames);
        const std::int64_t s1 = std::clamp<std::int64_t>(s0 + std::llround(length * a.sample_rate), s0, frames);
        a.samples = std::vector<float>(a.samples.begin() + s0 * a.channels, a.samples.begin() + s1 * a.channels);
    }
    if (take.analog && take.analog->rate_hz > 0) {
        AnalogData& an = *take.analog;
        const Eigen::Index n = an.samples.rows();
        const Eigen::Index s0 = std::clamp<Eigen::Index>(std::llround(t0 * an.rate_hz), 0, n);
        const Eigen::Index s1 = std::clamp<Eigen::Index>(s0 + std::llround(length * an.rate_hz), s0, n);
        an.samples = Eigen::MatrixXd(an.samples.middleRows(s0, s1 - s0));
    }
    return take;
}

}  // namespace mofrag::replay
