#include "capture/vicon_wire.h"

#include <cmath>
#include <cstring>
#include <string_view>

#include "replay/utf8.h"

namespace mofrag::capture::wire {

const char* error_name(WireError e) {
    switch (e) {
        case WireError::None: return "ok";
        case WireError::Truncated: return "truncated";
        case WireError::BadTag: return "bad packet tag";
        case WireError::BadLength: return "bad packet length";
        case WireError::TooMany: return "element count exceeds the bytes left";
        case WireError::NonFinite: return "non-finite value";
        case WireError::BadValue: return "value out of range";
    }
    return "unknown";
}

std::string Status::message() const {
    return std::string(error_name(error)) + " at byte " + std::to_string(offset);
}

void ServerPacket::clear() {
    has_object_enums = false;
    object_enums.clear();
    has_contents = false;
    frame_period_ticks.reset();
    subject_count = 0;  // keep `subjects` elements so their strings keep capacity
    frame_id.reset();
    timecode.reset();
    has_labeled = false;
    labeled.clear();
    has_unlabeled = false;
    unlabeled.clear();
    has_latency = false;
    latency.clear();
    axis_orientation.reset();
    has_frame_rates = false;
    frame_rates.clear();
    hardware_frame.reset();
    ping.reset();
    unknown_objects = 0;
    nonfinite_samples = 0;
}

void ClientPacket::clear() {
    has_object_enums = false;
    object_enums.clear();
    pull_requests = 0;
    streaming.reset();
    next_frame_credit = 0;
    pings.clear();
    ignored_objects = 0;
}

namespace {

// Bounded little-endian reader over [p, end). Every read checks the remaining bytes first;
// the first failure sticks (later reads fail too) and records where it happened.
class Reader {
public:
    Reader(const std::uint8_t* base, const std::uint8_t* p, const std::uint8_t* end)
        : base_(base), p_(p), end_(end) {}
    std::size_t left() const { return static_cast<std::size_t>(end_ - p_); }
    std::size_t offset() const { return static_cast<std::size_t>(p_ - base_); }
    const std::uint8_t* pos() const { return p_; }
    bool ok() const { return status_.ok(); }
    const Status& status() const { return status_; }
    void fail(WireError e) {
        if (status_.ok()) status_ = Status{e, offset()};
    }
    template <class T>
    bool get(T& v) {
        if (!ok()) return false;
        if (left() < sizeof(T)) {
            fail(WireError::Truncated);
            return false;
        }
        std::memcpy(&v, p_, sizeof(T));
        p_ += sizeof(T);
        return true;
    }
    /// A float or double that must be finite; a NaN or infinity fails where it starts.
    template <class T>
    bool finite(T& v) {
        if (!get(v)) return false;
        if (!std::isfinite(v)) {
            p_ -= sizeof(T);
            fail(WireError::NonFinite);
            return false;
        }
        return true;
    }
    bool f64(double& v) { return finite(v); }
    bool f32(float& v) { return finite(v); }
    bool boolean(bool& b) {
        std::uint8_t v = 0;
        if (!get(v)) return false;
        if (v > 1) {
            --p_;
            fail(WireError::BadValue);
            return false;
        }
        b = v != 0;
        return true;
    }
    bool str(std::string& s) {
        std::uint32_t n = 0;
        if (!get(n)) return false;
        if (n > left()) {
            fail(WireError::Truncated);
            return false;
        }
        // Names are text for files and JSON: bytes that are not UTF-8 are read as Latin-1
        // (the one reading that keeps every byte), as C3D labels are.
        s = replay::utf8_or_latin1(std::string_view(reinterpret_cast<const char*>(p_), n));
        p_ += n;
        return true;
    }
    // Element count of a container whose elements need at least `min_bytes` each.
    bool count(std::uint32_t& n, std::size_t min_bytes) {
        if (!get(n)) return false;
        if (min_bytes > 0 && n > left() / min_bytes) {
            fail(WireError::TooMany);
            return false;
        }
        return true;
    }
    void skip_to(const std::uint8_t* q) { p_ = q; }

private:
    const std::uint8_t* base_;
    const std::uint8_t* p_;
    const std::uint8_t* end_;
    Status status_;
};

bool read_enum_set(Reader& r, std::vector<std::uint32_t>& out) {
    std::uint32_t n = 0;
    if (!r.count(n, 4)) return false;
    out.resize(n);
    for (auto& v : out)
        if (!r.get(v)) return false;
    return true;
}

bool read_timecode(Reader& r, WireTimecode& t) {
    return r.get(t.hours) && r.get(t.minutes) && r.get(t.seconds) && r.get(t.frames) &&
           r.get(t.subframe) && r.get(t.subframes_per_frame) && r.get(t.standard) &&
           r.get(t.user_bits) && r.get(t.field_flag);
}

bool read_subject(Reader& r, WireSubject& s) {
    if (!r.get(s.subject_id) || !r.str(s.name)) return false;
    std::uint32_t n = 0;
    if (!r.count(n, 4 + 4 + 24 + 4)) return false;
    s.segments.resize(n);
    for (auto& g : s.segments) {
        if (!r.get(g.parent_id) || !r.get(g.segment_id)) return false;
        for (float& b : g.bounds)
            if (!r.f32(b)) return false;
        if (!r.str(g.name)) return false;
    }
    if (!r.count(n, 8)) return false;
    s.markers.resize(n);
    for (auto& m : s.markers)
        if (!r.get(m.marker_id) || !r.str(m.name)) return false;
    if (!r.count(n, 8)) return false;
    s.attachments.resize(n);
    for (auto& a : s.attachments)
        if (!r.get(a.first) || !r.get(a.second)) return false;
    return true;
}

// Doubles of a marker sample, NaN and infinity allowed: the caller drops the sample.
bool read_sample_doubles(Reader& r, double* v, int n) {
    for (int i = 0; i < n; ++i)
        if (!r.get(v[i])) return false;
    return true;
}

bool all_finite(const double* v, int n) {
    for (int i = 0; i < n; ++i)
        if (!std::isfinite(v[i])) return false;
    return true;
}

bool read_named_doubles(Reader& r, std::vector<std::pair<std::string, double>>& out) {
    std::uint32_t n = 0;
    if (!r.count(n, 4 + 8)) return false;
    out.resize(n);
    for (auto& [name, v] : out)
        if (!r.str(name) || !r.f64(v)) return false;
    return true;
}

// Walks the objects of one packet, calling `on(type, reader)` with a reader bounded to the
// object. Returns the first error (header, object header or payload).
template <class F>
Status walk(const std::uint8_t* data, std::size_t size, F&& on) noexcept {
    if (size < kHeaderBytes) return Status{WireError::Truncated, size};
    std::uint32_t tag = 0, len = 0;
    std::memcpy(&tag, data, 4);
    std::memcpy(&len, data + 4, 4);
    if (tag != kPacketTag) return Status{WireError::BadTag, 0};
    if (static_cast<std::size_t>(len) != size - kHeaderBytes) return Status{WireError::BadLength, 4};
    const std::uint8_t* p = data + kHeaderBytes;
    const std::uint8_t* end = data + size;
    while (p != end) {
        if (static_cast<std::size_t>(end - p) < kHeaderBytes)
            return Status{WireError::Truncated, static_cast<std::size_t>(p - data)};
        std::uint32_t t = 0, n = 0;
        std::memcpy(&t, p, 4);
        std::memcpy(&n, p + 4, 4);
        const std::uint8_t* body = p + kHeaderBytes;
        if (static_cast<std::size_t>(end - body) < n)
            return Status{WireError::Truncated, static_cast<std::size_t>(p + 4 - data)};
        Reader r(data, body, body + n);
        on(t, r);
        if (!r.ok()) return r.status();
        p = body + n;  // unread bytes at the end of an object are skipped, as the SDK does
    }
    return Status{};
}

}  // namespace

Status packet_length(const std::uint8_t* header8, std::uint32_t max_len, std::uint32_t* len) {
    std::uint32_t tag = 0;
    std::memcpy(&tag, header8, 4);
    std::memcpy(len, header8 + 4, 4);
    if (tag != kPacketTag) return Status{WireError::BadTag, 0};
    if (*len > max_len) return Status{WireError::BadLength, 4};
    return Status{};
}

Status decode_server_packet(const std::uint8_t* data, std::size_t size, ServerPacket& out) noexcept {
    out.clear();
    return walk(data, size, [&out](std::uint32_t t, Reader& r) {
        switch (t) {
            case type::ObjectEnums:
                out.has_object_enums = true;
                read_enum_set(r, out.object_enums);
                break;
            case type::Contents: {
                // map<Enum, UInt32> then set<Enum>; only checked for shape.
                out.has_contents = true;
                std::uint32_t n = 0, k = 0, v = 0;
                if (!r.count(n, 8)) break;
                for (std::uint32_t i = 0; i < n; ++i)
                    if (!r.get(k) || !r.get(v)) break;
                if (!r.count(n, 4)) break;
                for (std::uint32_t i = 0; i < n; ++i)
                    if (!r.get(k)) break;
                break;
            }
            case type::StreamInfo: {
                std::int64_t v = 0;
                if (r.get(v)) out.frame_period_ticks = v;
                break;
            }
            case type::SubjectInfo: {
                if (out.subjects.size() <= out.subject_count) out.subjects.resize(out.subject_count + 1);
                if (read_subject(r, out.subjects[out.subject_count])) ++out.subject_count;
                break;
            }
            case type::FrameInfo: {
                std::uint32_t v = 0;
                if (!r.get(v)) break;
                if (v == kNoFrame) {
                    r.fail(WireError::BadValue);
                    break;
                }
                out.frame_id = v;
                break;
            }
            case type::Timecode: {
                WireTimecode tc;
                if (read_timecode(r, tc)) out.timecode = tc;
                break;
            }
            case type::LabeledRecons: {
                out.has_labeled = true;
                std::uint32_t n = 0;
                if (!r.count(n, 116)) break;
                out.labeled.resize(n);
                std::size_t kept = 0;
                for (std::uint32_t e = 0; e < n; ++e) {
                    LabeledRecon& m = out.labeled[kept];
                    if (!r.get(m.subject_id) || !r.get(m.marker_id) || !r.get(m.radius) ||
                        !read_sample_doubles(r, m.position, 3) || !read_sample_doubles(r, m.covariance, 9) ||
                        !r.get(m.trajectory_id))
                        break;
                    // One bad sample costs that marker in this frame, never the frame or the link.
                    if (std::isfinite(m.radius) && all_finite(m.position, 3) && all_finite(m.covariance, 9))
                        ++kept;
                    else
                        ++out.nonfinite_samples;
                }
                out.labeled.resize(kept);
                break;
            }
            case type::UnlabeledRecons: {
                out.has_unlabeled = true;
                std::uint32_t n = 0;
                if (!r.count(n, 108)) break;
                out.unlabeled.resize(n);
                std::size_t kept = 0;
                for (std::uint32_t e = 0; e < n; ++e) {
                    UnlabeledRecon& m = out.unlabeled[kept];
                    if (!r.get(m.radius) || !read_sample_doubles(r, m.position, 3) ||
                        !read_sample_doubles(r, m.covariance, 9) || !r.get(m.trajectory_id))
                        break;
                    if (std::isfinite(m.radius) && all_finite(m.position, 3) && all_finite(m.covariance, 9))
                        ++kept;
                    else
                        ++out.nonfinite_samples;
                }
                out.unlabeled.resize(kept);
                break;
            }
            case type::LatencyInfo:
                out.has_latency = true;
                read_named_doubles(r, out.latency);
                break;
            case type::ApplicationInfo: {
                std::uint8_t v = 0;
                if (r.get(v)) out.axis_orientation = v;
                break;
            }
            case type::FrameRateInfo:
                out.has_frame_rates = true;
                read_named_doubles(r, out.frame_rates);
                break;
            case type::HardwareFrameInfo: {
                std::uint32_t v = 0;
                if (r.get(v)) out.hardware_frame = v;
                break;
            }
            case type::Ping: {
                std::uint64_t v = 0;
                if (r.get(v)) out.ping = v;
                break;
            }
            default: ++out.unknown_objects; break;
        }
    });
}

Status decode_client_packet(const std::uint8_t* data, std::size_t size, ClientPacket& out) noexcept {
    out.clear();
    return walk(data, size, [&out](std::uint32_t t, Reader& r) {
        switch (t) {
            case type::ObjectEnums:
                out.has_object_enums = true;
                read_enum_set(r, out.object_enums);
                break;
            case type::RequestFrame: {
                bool streaming = false;
                if (!r.boolean(streaming)) break;
                out.streaming = streaming;
                if (!streaming) ++out.pull_requests;
                break;
            }
            case type::RequestNextFrame: {
                std::uint32_t n = 0;
                if (r.get(n)) out.next_frame_credit += n;
                break;
            }
            case type::Ping: {
                std::uint64_t id = 0;
                if (r.get(id)) out.pings.push_back(id);
                break;
            }
            default: ++out.ignored_objects; break;
        }
    });
}

void Writer::raw(const void* p, std::size_t n) {
    const auto* b = static_cast<const std::uint8_t*>(p);
    out_.insert(out_.end(), b, b + n);
}

void Writer::str(std::string_view s) {
    u32(static_cast<std::uint32_t>(s.size()));
    raw(s.data(), s.size());
}

std::size_t Writer::begin_packet() {
    const std::size_t pos = out_.size();
    u32(kPacketTag);
    u32(0);
    return pos;
}

std::size_t Writer::begin_object(std::uint32_t t) {
    const std::size_t pos = out_.size();
    u32(t);
    u32(0);
    return pos;
}

void Writer::end(std::size_t pos) {
    const auto len = static_cast<std::uint32_t>(out_.size() - pos - kHeaderBytes);
    std::memcpy(out_.data() + pos + 4, &len, 4);
}

namespace {

void write_doubles(Writer& w, const double* v, int n) {
    for (int i = 0; i < n; ++i) w.f64(v[i]);
}

void write_named_doubles(Writer& w, const std::vector<std::pair<std::string, double>>& v) {
    w.u32(static_cast<std::uint32_t>(v.size()));
    for (const auto& [name, x] : v) {
        w.str(name);
        w.f64(x);
    }
}

}  // namespace

void encode_server_packet(const ServerPacket& p, std::vector<std::uint8_t>& out) {
    Writer w(out);
    const std::size_t pk = w.begin_packet();
    std::size_t o = 0;
    if (p.has_object_enums) {
        o = w.begin_object(type::ObjectEnums);
        w.u32(static_cast<std::uint32_t>(p.object_enums.size()));
        for (auto v : p.object_enums) w.u32(v);
        w.end(o);
    }
    if (p.has_contents) {
        o = w.begin_object(type::Contents);
        w.u32(0);
        w.u32(0);
        w.end(o);
    }
    if (p.frame_period_ticks) {
        o = w.begin_object(type::StreamInfo);
        w.i64(*p.frame_period_ticks);
        w.end(o);
    }
    if (p.axis_orientation) {
        o = w.begin_object(type::ApplicationInfo);
        w.u8(*p.axis_orientation);
        w.end(o);
    }
    for (std::size_t i = 0; i < p.subject_count && i < p.subjects.size(); ++i) {
        const WireSubject& s = p.subjects[i];
        o = w.begin_object(type::SubjectInfo);
        w.u32(s.subject_id);
        w.str(s.name);
        w.u32(static_cast<std::uint32_t>(s.segments.size()));
        for (const auto& g : s.segments) {
            w.u32(g.parent_id);
            w.u32(g.segment_id);
            for (float b : g.bounds) w.f32(b);
            w.str(g.name);
        }
        w.u32(static_cast<std::uint32_t>(s.markers.size()));
        for (const auto& m : s.markers) {
            w.u32(m.marker_id);
            w.str(m.name);
        }
        w.u32(static_cast<std::uint32_t>(s.attachments.size()));
        for (const auto& a : s.attachments) {
            w.u32(a.first);
            w.u32(a.second);
        }
        w.end(o);
    }
    if (p.frame_id) {
        o = w.begin_object(type::FrameInfo);
        w.u32(*p.frame_id);
        w.end(o);
    }
    if (p.hardware_frame) {
        o = w.begin_object(type::HardwareFrameInfo);
        w.u32(*p.hardware_frame);
        w.end(o);
    }
    if (p.timecode) {
        const WireTimecode& t = *p.timecode;
        o = w.begin_object(type::Timecode);
        w.u8(t.hours);
        w.u8(t.minutes);
        w.u8(t.seconds);
        w.u8(t.frames);
        w.u16(t.subframe);
        w.u16(t.subframes_per_frame);
        w.u32(t.standard);
        w.u32(t.user_bits);
        w.u8(t.field_flag);
        w.end(o);
    }
    if (p.has_latency) {
        o = w.begin_object(type::LatencyInfo);
        write_named_doubles(w, p.latency);
        w.end(o);
    }
    if (p.has_frame_rates) {
        o = w.begin_object(type::FrameRateInfo);
        write_named_doubles(w, p.frame_rates);
        w.end(o);
    }
    if (p.has_labeled) {
        o = w.begin_object(type::LabeledRecons);
        w.u32(static_cast<std::uint32_t>(p.labeled.size()));
        for (const auto& m : p.labeled) {
            w.u32(m.subject_id);
            w.u32(m.marker_id);
            w.f64(m.radius);
            write_doubles(w, m.position, 3);
            write_doubles(w, m.covariance, 9);
            w.u32(m.trajectory_id);
        }
        w.end(o);
    }
    if (p.has_unlabeled) {
        o = w.begin_object(type::UnlabeledRecons);
        w.u32(static_cast<std::uint32_t>(p.unlabeled.size()));
        for (const auto& m : p.unlabeled) {
            w.f64(m.radius);
            write_doubles(w, m.position, 3);
            write_doubles(w, m.covariance, 9);
            w.u32(m.trajectory_id);
        }
        w.end(o);
    }
    if (p.ping) {
        o = w.begin_object(type::Ping);
        w.u64(*p.ping);
        w.end(o);
    }
    w.end(pk);
}

void encode_client_packet(const ClientPacket& p, std::vector<std::uint8_t>& out) {
    Writer w(out);
    const std::size_t pk = w.begin_packet();
    std::size_t o = 0;
    if (p.has_object_enums) {
        o = w.begin_object(type::ObjectEnums);
        w.u32(static_cast<std::uint32_t>(p.object_enums.size()));
        for (auto v : p.object_enums) w.u32(v);
        w.end(o);
    }
    for (int i = 0; i < p.pull_requests; ++i) {
        o = w.begin_object(type::RequestFrame);
        w.u8(0);
        w.end(o);
    }
    if (p.streaming) {
        o = w.begin_object(type::RequestFrame);
        w.u8(*p.streaming ? 1 : 0);
        w.end(o);
    }
    if (p.next_frame_credit > 0) {
        o = w.begin_object(type::RequestNextFrame);
        w.u32(static_cast<std::uint32_t>(p.next_frame_credit));
        w.end(o);
    }
    for (auto id : p.pings) {
        o = w.begin_object(type::Ping);
        w.u64(id);
        w.end(o);
    }
    w.end(pk);
}

std::uint32_t wire_standard_from_api(int api) {
    // API: None 0, PAL 1, NTSC 2, NTSCDrop 3, Film 4, NTSCFilm 5, ATSC 6; wire = API - 1.
    if (api >= 1 && api <= 6) return static_cast<std::uint32_t>(api - 1);
    return kNoTimecodeStandard;
}

int api_standard_from_wire(std::uint32_t wire_standard) {
    return wire_standard <= 5 ? static_cast<int>(wire_standard) + 1 : 0;
}

}  // namespace mofrag::capture::wire
