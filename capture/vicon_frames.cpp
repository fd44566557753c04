#include "capture/vicon_frames.h"

#include <algorithm>
#include <cmath>

#include "core/error.h"

namespace mofrag::capture {

bool is_unlabeled_name(const std::string& name) { return name.empty() || name.front() == '*'; }

wire::WireTimecode to_wire(const Timecode& tc) {
    wire::WireTimecode w;
    w.hours = static_cast<std::uint8_t>(std::clamp(tc.hours, 0, 255));
    w.minutes = static_cast<std::uint8_t>(std::clamp(tc.minutes, 0, 255));
    w.seconds = static_cast<std::uint8_t>(std::clamp(tc.seconds, 0, 255));
    w.frames = static_cast<std::uint8_t>(std::clamp(tc.frames, 0, 255));
    w.subframe = static_cast<std::uint16_t>(std::clamp(tc.subframe, 0, 65535));
    w.subframes_per_frame = static_cast<std::uint16_t>(std::clamp(tc.subframes_per_frame, 0, 65535));
    w.standard = wire::wire_standard_from_api(static_cast<int>(tc.standard));
    w.user_bits = tc.user_bits;
    w.field_flag = tc.field_flag ? 1 : 0;
    return w;
}

std::optional<Timecode> from_wire(const wire::WireTimecode& w) {
    const int api = wire::api_standard_from_wire(w.standard);
    if (api == 0) return std::nullopt;
    Timecode tc;
    tc.hours = w.hours;
    tc.minutes = w.minutes;
    tc.seconds = w.seconds;
    tc.frames = w.frames;
    tc.subframe = w.subframe;
    tc.subframes_per_frame = std::max<int>(1, w.subframes_per_frame);
    tc.standard = static_cast<TimecodeStandard>(api);
    tc.user_bits = w.user_bits;
    tc.field_flag = w.field_flag != 0;
    return tc;
}

const std::vector<std::uint32_t>& served_object_types() {
    namespace t = wire::type;
    static const std::vector<std::uint32_t> types = {
        t::StreamInfo,  t::SubjectInfo,     t::FrameInfo,     t::LabeledRecons, t::UnlabeledRecons,
        t::Timecode,    t::LatencyInfo,     t::ApplicationInfo, t::FrameRateInfo, t::Ping,
        t::Contents};
    return types;
}

void encode_object_enums_packet(std::vector<std::uint8_t>& out) {
    wire::ServerPacket p;
    p.has_object_enums = true;
    p.object_enums = served_object_types();
    wire::encode_server_packet(p, out);
}

TakeFrameEncoder::TakeFrameEncoder(const Take& take, const std::string& subject, double serve_rate_hz)
    : take_(take) {
    MOFRAG_ASSERT(take.frame_count() > 0 && serve_rate_hz > 0);
    packet_.has_contents = true;
    packet_.frame_period_ticks = static_cast<std::int64_t>(std::llround(wire::kTicksPerSecond / serve_rate_hz));
    packet_.axis_orientation = 0;  // Z-up: the SDK's default axis mapping is then the identity
    packet_.subjects.resize(1);
    packet_.subject_count = 1;
    wire::WireSubject& s = packet_.subjects[0];
    s.subject_id = 1;
    s.name = subject;
    for (int i = 0; i < take.marker_count(); ++i) {
        const std::string& name = take.layout[i].name;
        if (is_unlabeled_name(name)) {
            unlabeled_rows_.push_back(i);
        } else {
            labeled_rows_.push_back(i);
            s.markers.push_back({static_cast<std::uint32_t>(i), name});
        }
    }
    packet_.has_latency = true;
    packet_.has_labeled = true;
    packet_.has_unlabeled = true;
    packet_.labeled.reserve(labeled_rows_.size());
    packet_.unlabeled.reserve(unlabeled_rows_.size());
}

std::uint32_t TakeFrameEncoder::frame_id(std::int64_t n) const {
    return static_cast<std::uint32_t>((take_.first_frame - 1 + n) & 0x7FFFFFFF);
}

void TakeFrameEncoder::encode(std::int64_t n, std::vector<std::uint8_t>& out) {
    const std::int64_t count = take_.frame_count();
    const std::int64_t k = ((n % count) + count) % count;
    const MarkerFrame& f = take_.frames[static_cast<std::size_t>(k)];
    packet_.frame_id = frame_id(n);
    if (f.timecode)
        packet_.timecode = to_wire(*f.timecode);
    else if (take_.start_timecode)
        packet_.timecode = to_wire(advance_timecode(*take_.start_timecode, k, take_.rate_hz));
    else
        packet_.timecode = wire::WireTimecode{};  // standard 0xFFFFFFFF: "no timecode"
    packet_.labeled.clear();
    packet_.unlabeled.clear();
    const int rows = f.size();
    for (int i : labeled_rows_) {
        if (i >= rows || !f.valid(i)) continue;  // occluded: absent from the labelled set
        wire::LabeledRecon r;
        r.subject_id = 1;
        r.marker_id = static_cast<std::uint32_t>(i);
        for (int a = 0; a < 3; ++a) r.position[a] = f.P(i, a);
        r.trajectory_id = static_cast<std::uint32_t>(i);
        if (std::isfinite(r.position[0]) && std::isfinite(r.position[1]) && std::isfinite(r.position[2]))
            packet_.labeled.push_back(r);
    }
    for (int i : unlabeled_rows_) {
        if (i >= rows || !f.valid(i)) continue;
        wire::UnlabeledRecon r;
        for (int a = 0; a < 3; ++a) r.position[a] = f.P(i, a);
        r.trajectory_id = static_cast<std::uint32_t>(i);
        if (std::isfinite(r.position[0]) && std::isfinite(r.position[1]) && std::isfinite(r.position[2]))
            packet_.unlabeled.push_back(r);
    }
    wire::encode_server_packet(packet_, out);
}

void FrameAssembler::update_subjects(const wire::ServerPacket& p) {
    bool same = subjects_.size() == p.subject_count;
    for (std::size_t i = 0; same && i < p.subject_count; ++i) {
        const auto& a = subjects_[i];
        const auto& b = p.subjects[i];
        same = a.subject_id == b.subject_id && a.name == b.name && a.markers.size() == b.markers.size();
        for (std::size_t m = 0; same && m < a.markers.size(); ++m)
            same = a.markers[m].marker_id == b.markers[m].marker_id && a.markers[m].name == b.markers[m].name;
    }
    if (same) return;
    subjects_.assign(p.subjects.begin(), p.subjects.begin() + static_cast<std::ptrdiff_t>(p.subject_count));
    rows_.clear();
    const bool prefix = p.subject_count > 1;
    for (const auto& s : subjects_) {
        for (const auto& m : s.markers) {
            const std::string name = prefix ? s.name + ":" + m.name : m.name;
            auto row = layout_.index_of(name);
            if (!row) {
                layout_.add(MarkerInfo{name, MarkerGroup::Other, std::nullopt});
                row = layout_.size() - 1;
            }
            const std::uint64_t key = (static_cast<std::uint64_t>(s.subject_id) << 32) | m.marker_id;
            rows_.emplace(key, *row);  // first duplicate wins, as in the SDK
        }
    }
}

bool FrameAssembler::assemble(const wire::ServerPacket& p, double receive_time_s, MarkerFrame& out) {
    if (p.frame_period_ticks) rate_hz_ = *p.frame_period_ticks > 0 ? wire::kTicksPerSecond / static_cast<double>(*p.frame_period_ticks) : 0;
    if (p.subject_count > 0) update_subjects(p);
    if (!p.frame_id) return false;
    const int n = layout_.size();
    if (out.size() != n || static_cast<int>(out.state.size()) != n || out.residual.size() != n) out = MarkerFrame(n);
    std::fill(out.state.begin(), out.state.end(), SampleState::Occluded);
    out.P.setZero();
    out.residual.setZero();
    for (const auto& r : p.labeled) {
        const std::uint64_t key = (static_cast<std::uint64_t>(r.subject_id) << 32) | r.marker_id;
        const auto it = rows_.find(key);
        if (it == rows_.end()) {
            ++unknown_records_;
            continue;
        }
        const int i = it->second;
        out.P(i, 0) = r.position[0];
        out.P(i, 1) = r.position[1];
        out.P(i, 2) = r.position[2];
        out.state[static_cast<std::size_t>(i)] = SampleState::Measured;
    }
    unlabeled_ = static_cast<int>(p.unlabeled.size());
    out.index = static_cast<std::int64_t>(*p.frame_id) + 1;
    out.receive_time_s = receive_time_s;
    out.source_time_s = rate_hz_ > 0 ? static_cast<double>(out.index) / rate_hz_ : receive_time_s;
    out.timecode = p.timecode ? from_wire(*p.timecode) : std::nullopt;
    return true;
}

}  // namespace mofrag::capture
