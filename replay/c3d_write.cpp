// C3D writer (Intel, float storage) and the streaming writer used while recording.
#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <fstream>
#include <tuple>

#include "core/error.h"
#include "replay/c3d.h"

namespace mofrag::replay {

namespace {

constexpr std::size_t kBlock = 512;

void put_u16(std::string& s, std::size_t at, std::uint16_t v) {
    s[at] = static_cast<char>(v & 0xff);
    s[at + 1] = static_cast<char>(v >> 8);
}
void put_f32(std::string& s, std::size_t at, float f) {
    std::uint32_t b;
    std::memcpy(&b, &f, 4);
    for (int k = 0; k < 4; ++k) s[at + static_cast<std::size_t>(k)] = static_cast<char>((b >> (8 * k)) & 0xff);
}
void put_f32(unsigned char* p, float f) {
    std::uint32_t b;
    std::memcpy(&b, &f, 4);
    for (int k = 0; k < 4; ++k) p[k] = static_cast<unsigned char>((b >> (8 * k)) & 0xff);
}

/// Builds the parameter section: groups and parameters, each record with its own
/// next-record offset; the last record's offset is 0.
class ParamBuilder {
public:
    ParamBuilder() : out_(4, '\0') {}

    void group(int id, const std::string& name, const std::string& desc) {
        begin(name, -id);
        out_.push_back(static_cast<char>(desc.size()));
        out_ += desc;
    }
    /// Returns the byte of the data inside the section.
    std::size_t chars(int gid, const std::string& name, const std::string& value, const std::string& desc = "") {
        return param(gid, name, -1, {static_cast<int>(value.size())}, value, desc);
    }
    std::size_t strings(int gid, const std::string& name, const std::vector<std::string>& values, const std::string& desc = "") {
        std::size_t len = 1;
        for (auto& v : values) len = std::max(len, v.size());
        if (len > 255) throw Error("C3D parameter " + name + ": entry longer than 255 characters");
        std::string data;
        for (auto& v : values) data += v + std::string(len - v.size(), ' ');
        return param(gid, name, -1, {static_cast<int>(len), static_cast<int>(values.size())}, data, desc);
    }
    std::size_t int16s(int gid, const std::string& name, const std::vector<int>& values, bool scalar, const std::string& desc = "") {
        std::string data;
        for (int v : values) {
            data.push_back(static_cast<char>(v & 0xff));
            data.push_back(static_cast<char>((v >> 8) & 0xff));
        }
        return param(gid, name, 2, scalar ? std::vector<int>{} : std::vector<int>{static_cast<int>(values.size())}, data, desc);
    }
    std::size_t floats(int gid, const std::string& name, const std::vector<float>& values, std::vector<int> dims,
                       const std::string& desc = "") {
        std::string data(values.size() * 4, '\0');
        for (std::size_t i = 0; i < values.size(); ++i) put_f32(data, 4 * i, values[i]);
        return param(gid, name, 4, std::move(dims), data, desc);
    }
    /// The finished section, padded to whole blocks; the 4-byte section header is filled in.
    std::string finish() {
        if (last_off_ != std::string::npos) put_u16(out_, last_off_, 0);
        out_.push_back('\0');  // a zero name length ends the list for sequential readers
        out_.push_back('\0');
        const std::size_t blocks = (out_.size() + kBlock - 1) / kBlock;
        if (blocks > 255) throw Error("C3D parameter section would need " + std::to_string(blocks) + " blocks (at most 255)");
        out_.resize(blocks * kBlock, '\0');
        out_[0] = 1;
        out_[1] = 0x50;
        out_[2] = static_cast<char>(blocks);
        out_[3] = 84;  // Intel
        return out_;
    }

private:
    std::string out_;
    std::size_t last_off_ = std::string::npos;

    void begin(const std::string& name, int gid) {
        if (name.empty() || name.size() > 127) throw Error("C3D parameter name '" + name + "' has a bad length");
        if (last_off_ != std::string::npos) put_u16(out_, last_off_, static_cast<std::uint16_t>(out_.size() - last_off_));
        out_.push_back(static_cast<char>(name.size()));
        out_.push_back(static_cast<char>(static_cast<std::int8_t>(gid)));
        out_ += name;
        last_off_ = out_.size();
        out_ += std::string(2, '\0');
    }
    std::size_t param(int gid, const std::string& name, int type, std::vector<int> dims, const std::string& data,
                      const std::string& desc) {
        if (dims.size() > 7) throw Error("C3D parameter " + name + ": too many dimensions");
        for (int d : dims)
            if (d < 0 || d > 255) throw Error("C3D parameter " + name + ": dimension " + std::to_string(d) + " exceeds 255");
        begin(name, gid);
        out_.push_back(static_cast<char>(static_cast<std::int8_t>(type)));
        out_.push_back(static_cast<char>(dims.size()));
        for (int d : dims) out_.push_back(static_cast<char>(d));
        const std::size_t at = out_.size();
        out_ += data;
        const std::size_t span = out_.size() - last_off_;
        if (span + 1 + desc.size() > 65535) throw Error("C3D parameter " + name + " is too large for one record");
        out_.push_back(static_cast<char>(desc.size()));
        out_ += desc;
        return at;
    }
};

/// Splits labels into chunks of 255 for LABELS, LABELS2, LABELS3, …
void chunked_strings(ParamBuilder& pb, int gid, const std::string& base, const std::vector<std::string>& all,
                     const std::string& desc) {
    if (all.empty()) {
        pb.strings(gid, base, {}, desc);
        return;
    }
    for (std::size_t k = 0; k * 255 < all.size(); ++k) {
        const auto b = all.begin() + static_cast<std::ptrdiff_t>(k * 255);
        const auto e = all.begin() + static_cast<std::ptrdiff_t>(std::min(all.size(), (k + 1) * 255));
        pb.strings(gid, k == 0 ? base : base + std::to_string(k + 1), std::vector<std::string>(b, e), desc);
    }
}

struct HeadOffsets {
    std::size_t point_frames = 0;  // 0 = absent
    bool point_frames_float = false;
    std::size_t long_frames = 0;
    std::size_t trial_end = 0;
    std::size_t data_offset = 0;
};

double residual_scale(const Take& take) {
    double max_res = 0;
    for (const auto& f : take.frames)
        for (int i = 0; i < f.size() && i < f.residual.size(); ++i)
            if (f.valid(i) && std::isfinite(f.residual[i])) max_res = std::max(max_res, static_cast<double>(f.residual[i]));
    if (auto it = take.metadata.find("c3d.point_scale"); it != take.metadata.end()) {
        char* end = nullptr;
        const double s = std::abs(std::strtod(it->second.c_str(), &end));
        if (end != it->second.c_str() && std::isfinite(s) && s > 0 && max_res / s <= 255.4) return s;
    }
    if (max_res <= 0) return 0.1;
    return max_res / 255.0;
}

std::string timecode_digits(const Timecode& tc) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%02d:%02d:%02d%c%02d", tc.hours, tc.minutes, tc.seconds,
                  tc.standard == TimecodeStandard::NTSCDrop ? ';' : ':', tc.frames);
    return buf;
}

std::string standard_name(TimecodeStandard s) {
    switch (s) {
        case TimecodeStandard::PAL: return "PAL";
        case TimecodeStandard::NTSC: return "NTSC";
        case TimecodeStandard::NTSCDrop: return "NTSC";
        case TimecodeStandard::Film: return "FILM";
        case TimecodeStandard::NTSCFilm: return "NTSCFILM";
        case TimecodeStandard::ATSC: return "ATSC";
        case TimecodeStandard::None: break;
    }
    return "NONE";
}

/// Header block and parameter section for `take`, with `frames` frames to follow.
/// `streaming`: POINT:FRAMES stays a 16-bit count (saturated) and POINT:LONG_FRAMES carries
/// the full count, so every count field has a fixed size and can be rewritten in place.
std::string c3d_head(const Take& take, std::int64_t frames, double scale, int analog_channels, int analog_ratio,
                     bool streaming, HeadOffsets* offs) {
    const int n = take.layout.size();
    if (n > 65535) throw Error("C3D cannot hold more than 65535 points per frame");
    if (frames > std::numeric_limits<std::int32_t>::max()) throw Error("C3D writer: more than 2^31 frames");
    if (!(take.rate_hz > 0) || !std::isfinite(take.rate_hz)) throw Error("C3D writer: take has no frame rate");
    if (take.first_frame < 1 || take.first_frame > std::numeric_limits<std::int32_t>::max())
        throw Error("C3D writer: first frame " + std::to_string(take.first_frame) + " out of range");
    const std::int64_t first = take.first_frame, last = take.first_frame + std::max<std::int64_t>(frames, 1) - 1;
    const int analog_words = analog_channels * analog_ratio;
    if (analog_words > 65535) throw Error("C3D writer: more than 65535 analog samples per frame");

    ParamBuilder pb;
    enum GroupId { PointGroup = 1, AnalogGroup, TrialGroup, EventGroup, TimecodeGroup, ManufacturerGroup, ForcePlatformGroup, MofragGroup };
    pb.group(PointGroup, "POINT", "3-D point parameters");
    pb.int16s(PointGroup, "USED", {n}, true, "number of points per frame");
    pb.floats(PointGroup, "SCALE", {static_cast<float>(-scale)}, {}, "negative: float storage; residual unit");
    pb.floats(PointGroup, "RATE", {static_cast<float>(take.rate_hz)}, {}, "frames per second");
    const std::size_t at_data_start = pb.int16s(PointGroup, "DATA_START", {0}, true, "first block of the data section");
    std::size_t at_frames;
    bool frames_float = !streaming && frames > 65535;
    if (frames_float)
        at_frames = pb.floats(PointGroup, "FRAMES", {static_cast<float>(frames)}, {}, "number of frames");
    else
        at_frames = pb.int16s(PointGroup, "FRAMES", {static_cast<int>(std::min<std::int64_t>(frames, 65535))}, true, "number of frames");
    std::size_t at_long = 0;
    if (streaming || frames > 65535)
        at_long = pb.floats(PointGroup, "LONG_FRAMES", {static_cast<float>(frames)}, {}, "number of frames");
    std::vector<std::string> labels = take.layout.names(), descs;
    bool any_desc = false;
    for (auto& l : labels) {
        auto it = take.metadata.find("c3d.description." + l);
        descs.push_back(it == take.metadata.end() ? "" : it->second);
        any_desc = any_desc || it != take.metadata.end();
    }
    chunked_strings(pb, PointGroup, "LABELS", labels, "point labels");
    if (any_desc) chunked_strings(pb, PointGroup, "DESCRIPTIONS", descs, "point descriptions");
    pb.chars(PointGroup, "UNITS", take.units.empty() ? std::string("mm") : take.units, "units of the coordinates");

    pb.group(AnalogGroup, "ANALOG", "analog channels");
    pb.int16s(AnalogGroup, "USED", {analog_channels}, true, "number of analog channels");
    pb.floats(AnalogGroup, "RATE", {static_cast<float>(take.rate_hz * std::max(analog_ratio, 1))}, {}, "samples per second");
    if (analog_channels > 0) {
        const AnalogData& a = *take.analog;
        if (analog_channels > 255) throw Error("C3D writer: more than 255 analog channels");
        std::vector<std::string> alabels(a.labels), aunits(a.units);
        alabels.resize(static_cast<std::size_t>(analog_channels));
        aunits.resize(static_cast<std::size_t>(analog_channels));
        for (int c = 0; c < analog_channels; ++c)
            if (alabels[static_cast<std::size_t>(c)].empty()) alabels[static_cast<std::size_t>(c)] = std::string("A") + std::to_string(c + 1);
        pb.strings(AnalogGroup, "LABELS", alabels, "channel labels");
        pb.strings(AnalogGroup, "UNITS", aunits, "channel units");
        std::vector<float> sc;
        std::vector<int> of;
        for (int c = 0; c < analog_channels; ++c) {
            const std::size_t cc = static_cast<std::size_t>(c);
            sc.push_back(static_cast<float>(cc < a.scale.size() ? a.scale[cc] : 1.0));
            of.push_back(static_cast<int>(cc < a.offset.size() ? a.offset[cc] : 0.0));
        }
        pb.floats(AnalogGroup, "SCALE", sc, {analog_channels}, "channel scale");
        pb.int16s(AnalogGroup, "OFFSET", of, false, "channel offset");
        pb.floats(AnalogGroup, "GEN_SCALE", {static_cast<float>(a.gen_scale)}, {}, "general scale");
        pb.chars(AnalogGroup, "FORMAT", "SIGNED");
        pb.int16s(AnalogGroup, "BITS", {16}, true);
    }

    pb.group(TrialGroup, "TRIAL", "trial frame range");
    pb.int16s(TrialGroup, "ACTUAL_START_FIELD", {static_cast<int>(first & 0xffff), static_cast<int>((first >> 16) & 0xffff)}, false);
    const std::size_t at_trial_end = pb.int16s(
        TrialGroup, "ACTUAL_END_FIELD", {static_cast<int>(last & 0xffff), static_cast<int>((last >> 16) & 0xffff)}, false);
    pb.floats(TrialGroup, "CAMERA_RATE", {static_cast<float>(take.rate_hz)}, {});

    // Events: seconds from frame 1 of the capture (the take counts from its first frame).
    const double t0 = static_cast<double>(take.first_frame - 1) / take.rate_hz;
    if (!take.events.empty()) {
        if (take.events.size() > 255) throw Error("C3D writer: more than 255 events");
        pb.group(EventGroup, "EVENT", "events");
        std::vector<std::string> el, ec, ed;
        std::vector<float> times;
        std::vector<int> icons, flags;
        for (const auto& e : take.events) {
            el.push_back(e.label);
            ec.push_back(e.context);
            ed.push_back(e.description);
            const double t = e.time_s + t0;
            const double minutes = std::floor(t / 60.0);
            times.push_back(static_cast<float>(minutes));
            times.push_back(static_cast<float>(t - minutes * 60.0));
            icons.push_back(0);
            flags.push_back(0);
        }
        const int ne = static_cast<int>(take.events.size());
        pb.int16s(EventGroup, "USED", {ne}, true, "number of events");
        pb.strings(EventGroup, "CONTEXTS", ec);
        pb.strings(EventGroup, "LABELS", el);
        pb.strings(EventGroup, "DESCRIPTIONS", ed);
        pb.floats(EventGroup, "TIMES", times, {2, ne}, "minutes, seconds");
        pb.int16s(EventGroup, "ICON_IDS", icons, false);
        pb.int16s(EventGroup, "GENERIC_FLAGS", flags, false);
    }

    std::optional<Timecode> tc = take.start_timecode;
    if (!tc && !take.frames.empty()) tc = take.frames.front().timecode;
    if (tc) {
        pb.group(TimecodeGroup, "TIMECODE", "SMPTE timecode of the first frame");
        pb.chars(TimecodeGroup, "STANDARD", standard_name(tc->standard));
        pb.int16s(TimecodeGroup, "DROP_FRAMES", {tc->standard == TimecodeStandard::NTSCDrop ? 1 : 0}, true);
        pb.int16s(TimecodeGroup, "SUBFRAMESPERFRAME", {std::max(1, tc->subframes_per_frame)}, true);
        pb.int16s(TimecodeGroup, "FIELD_NUMBERS", {tc->field_flag ? 1 : 0}, true);
        pb.int16s(TimecodeGroup, "USER_BITS", {static_cast<int>(tc->user_bits & 0xffff), static_cast<int>(tc->user_bits >> 16)}, false);
        pb.chars(TimecodeGroup, "TIMECODE", timecode_digits(*tc), "HH:MM:SS:FF of the first frame");
        pb.int16s(TimecodeGroup, "FIRST_FRAME", {tc->hours, tc->minutes, tc->seconds, tc->frames, tc->subframe}, false,
                  "hours, minutes, seconds, frames, subframe of the first frame");
    }
    pb.group(ManufacturerGroup, "MANUFACTURER", "writer");
    pb.chars(ManufacturerGroup, "COMPANY", "mofrag");
    pb.chars(ManufacturerGroup, "SOFTWARE", "mofrag");
    pb.chars(ManufacturerGroup, "VERSION_LABEL", "0.1.0");
    pb.group(ForcePlatformGroup, "FORCE_PLATFORM", "force platforms");
    pb.int16s(ForcePlatformGroup, "USED", {0}, true);
    // How the residual word tells estimates from measurements (read back by read_c3d).
    pb.group(MofragGroup, "MOFRAG", "mofrag sample states");
    pb.int16s(MofragGroup, "ESTIMATED_RESIDUAL", {0}, true,
              "a valid point with this residual (and no cameras) was filled or predicted, not measured");

    std::string params = pb.finish();
    const std::size_t pblocks = params.size() / kBlock;
    const std::size_t data_block = 2 + pblocks;
    if (data_block > 65535) throw Error("C3D writer: data section starts beyond block 65535");
    put_u16(params, at_data_start, static_cast<std::uint16_t>(data_block));

    std::string head(kBlock, '\0');
    head[0] = 2;
    head[1] = 0x50;
    put_u16(head, 2, static_cast<std::uint16_t>(n));
    put_u16(head, 4, static_cast<std::uint16_t>(analog_words));
    put_u16(head, 6, static_cast<std::uint16_t>(std::min<std::int64_t>(first, 65535)));
    put_u16(head, 8, static_cast<std::uint16_t>(std::min<std::int64_t>(frames > 0 ? last : first - 1 + 0, 65535)));
    put_u16(head, 10, 0);
    put_f32(head, 12, static_cast<float>(-scale));
    put_u16(head, 16, static_cast<std::uint16_t>(data_block));
    put_u16(head, 18, static_cast<std::uint16_t>(analog_channels > 0 ? analog_ratio : 0));
    put_f32(head, 20, static_cast<float>(take.rate_hz));
    put_u16(head, 298, 12345);
    const std::size_t hev = std::min<std::size_t>(take.events.size(), 18);
    put_u16(head, 300, static_cast<std::uint16_t>(hev));
    for (std::size_t i = 0; i < hev; ++i) {
        put_f32(head, 304 + 4 * i, static_cast<float>(take.events[i].time_s + t0));
        head[376 + i] = 1;
        std::string l = take.events[i].label.substr(0, 4);
        l.resize(4, ' ');
        std::memcpy(&head[396 + 4 * i], l.data(), 4);
    }
    if (offs) {
        offs->point_frames = kBlock + at_frames;
        offs->point_frames_float = frames_float;
        offs->long_frames = at_long ? kBlock + at_long : 0;
        offs->trial_end = kBlock + at_trial_end;
        offs->data_offset = (data_block - 1) * kBlock;
    }
    return head + params;
}

/// One frame of points (x, y, z, residual word) as Intel floats.
void encode_points(const MarkerFrame& f, int n, double scale, unsigned char* out) {
    for (int i = 0; i < n; ++i) {
        unsigned char* p = out + static_cast<std::size_t>(i) * 16;
        const bool ok = i < f.size() && f.valid(i);
        if (!ok) {
            put_f32(p, 0.f), put_f32(p + 4, 0.f), put_f32(p + 8, 0.f), put_f32(p + 12, -1.f);
            continue;
        }
        put_f32(p, static_cast<float>(f.P(i, 0)));
        put_f32(p + 4, static_cast<float>(f.P(i, 1)));
        put_f32(p + 8, static_cast<float>(f.P(i, 2)));
        // Residual 0 with an empty camera mask marks an estimate (filled or predicted: the C3D
        // convention for a processed point); a measurement is written with a residual of at
        // least one unit, so it never reads back as an estimate (MOFRAG:ESTIMATED_RESIDUAL).
        const SampleState st = f.state[static_cast<std::size_t>(i)];
        if (st == SampleState::Filled || st == SampleState::Predicted) {
            put_f32(p + 12, 0.f);
            continue;
        }
        double r = i < f.residual.size() ? static_cast<double>(f.residual[i]) : 0.0;
        if (!std::isfinite(r) || r < 0) r = 0;
        const double q = std::clamp(std::round(r / scale), 1.0, 255.0);
        put_f32(p + 12, static_cast<float>(q));
    }
}

void write_all(const std::filesystem::path& path, const std::string& bytes) {
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    if (!out) throw IoError(path, "cannot open for writing");
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    out.flush();
    if (!out) throw IoError(path, "write failed");
}

}  // namespace

std::string write_c3d_bytes(const Take& take) {
    const int n = take.layout.size();
    const std::int64_t frames = take.frame_count();
    for (const auto& f : take.frames)
        if (f.size() != n) throw Error("C3D writer: a frame has " + std::to_string(f.size()) + " markers, the layout " + std::to_string(n));
    int channels = 0, ratio = 0;
    if (take.analog && take.analog->samples.cols() > 0) {
        channels = static_cast<int>(take.analog->samples.cols());
        const auto rows = take.analog->samples.rows();
        if (frames > 0) {
            if (rows % frames != 0 || rows == 0)
                throw Error("C3D writer: " + std::to_string(rows) + " analog samples do not divide into " +
                            std::to_string(frames) + " frames");
            ratio = static_cast<int>(rows / frames);
        } else {
            ratio = std::max(1, static_cast<int>(std::lround(take.analog->rate_hz / take.rate_hz)));
        }
    }
    const double scale = residual_scale(take);
    std::string out = c3d_head(take, frames, scale, channels, ratio, false, nullptr);
    const std::size_t frame_bytes = (static_cast<std::size_t>(n) * 4 + static_cast<std::size_t>(channels * ratio)) * 4;
    const std::size_t data_at = out.size();
    const std::size_t total = data_at + frame_bytes * static_cast<std::size_t>(frames);
    out.resize((total + kBlock - 1) / kBlock * kBlock, '\0');
    auto* base = reinterpret_cast<unsigned char*>(out.data()) + data_at;
    for (std::int64_t f = 0; f < frames; ++f) {
        unsigned char* p = base + static_cast<std::size_t>(f) * frame_bytes;
        encode_points(take.frames[static_cast<std::size_t>(f)], n, scale, p);
        if (channels > 0) {
            const AnalogData& a = *take.analog;
            unsigned char* q = p + static_cast<std::size_t>(n) * 16;
            for (int s = 0; s < ratio; ++s)
                for (int c = 0; c < channels; ++c) {
                    const std::size_t cc = static_cast<std::size_t>(c);
                    const double sc = (cc < a.scale.size() ? a.scale[cc] : 1.0) * a.gen_scale;
                    const double off = cc < a.offset.size() ? static_cast<double>(static_cast<int>(a.offset[cc])) : 0.0;
                    const double v = a.samples(static_cast<Eigen::Index>(f) * ratio + s, c);
                    const double raw = sc != 0 && std::isfinite(sc) ? v / static_cast<float>(sc) + off : v;
                    put_f32(q + (static_cast<std::size_t>(s) * static_cast<std::size_t>(channels) + cc) * 4, static_cast<float>(raw));
                }
        }
    }
    return out;
}

void write_c3d(const std::filesystem::path& path, const Take& take) { write_all(path, write_c3d_bytes(take)); }

// ---------------------------------------------------------------------------------------
// Streaming writer.

C3dStreamWriter::~C3dStreamWriter() {
    try {
        close();
    } catch (...) {
    }
}

namespace {
void pwrite_all(int fd, const void* data, std::size_t size, std::int64_t at, const std::filesystem::path& path) {
    const char* p = static_cast<const char*>(data);
    while (size > 0) {
        const ssize_t w = ::pwrite(fd, p, size, static_cast<off_t>(at));
        if (w < 0) {
            if (errno == EINTR) continue;
            throw IoError(path, std::string("write failed: ") + std::strerror(errno));
        }
        p += w;
        size -= static_cast<std::size_t>(w);
        at += w;
    }
}
}  // namespace

// The header and parameters of a stream-written file (no frames yet). Residuals are written on
// a fixed 0.01 mm step (up to 2.55 mm), known before any frame.
static std::string stream_head(const MarkerLayout& layout, double rate_hz, std::int64_t first_frame,
                        const std::string& units, const std::optional<Timecode>& start, HeadOffsets* offs) {
    Take meta;
    meta.layout = layout;
    meta.rate_hz = rate_hz;
    meta.first_frame = first_frame;
    meta.units = units;
    meta.start_timecode = start;
    return c3d_head(meta, 0, 0.01, 0, 0, true, offs);
}

void C3dStreamWriter::open(const std::filesystem::path& path, const MarkerLayout& layout, double rate_hz,
                           const std::optional<Timecode>& start, std::int64_t first_frame, const std::string& units) {
    close();
    if (!(rate_hz > 0) || !std::isfinite(rate_hz)) throw Error("C3D stream writer: rate must be > 0");
    HeadOffsets offs;
    const std::string head = stream_head(layout, rate_hz, first_frame, units, start, &offs);
    const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    if (fd < 0) throw IoError(path, std::string("cannot open for writing: ") + std::strerror(errno));
    fd_ = fd;
    path_ = path;
    markers_ = layout.size();
    layout_ = layout;
    start_ = start;
    units_ = units;
    rate_hz_ = rate_hz;
    first_frame_ = first_frame;
    frames_ = frames_written_ = 0;
    data_offset_ = static_cast<std::int64_t>(offs.data_offset);
    off_point_frames_ = static_cast<std::int64_t>(offs.point_frames);
    off_long_frames_ = offs.long_frames ? static_cast<std::int64_t>(offs.long_frames) : -1;
    off_trial_end_ = static_cast<std::int64_t>(offs.trial_end);
    flush_every_ = std::max<std::int64_t>(1, static_cast<std::int64_t>(rate_hz * 0.25));
    buffer_.assign(static_cast<std::size_t>(flush_every_) * static_cast<std::size_t>(markers_) * 16, 0);
    buffered_ = 0;
    try {
        pwrite_all(fd_, head.data(), head.size(), 0, path_);
    } catch (...) {
        ::close(fd_);
        fd_ = -1;
        throw;
    }
}

void C3dStreamWriter::append(const MarkerFrame& frame) {
    if (fd_ < 0) throw Error("C3D stream writer: append on a closed writer");
    if (frame.size() != markers_)
        throw Error("C3D stream writer: frame has " + std::to_string(frame.size()) + " markers, layout " + std::to_string(markers_));
    const std::size_t fb = static_cast<std::size_t>(markers_) * 16;
    if (buffered_ + fb > buffer_.size()) flush();
    encode_points(frame, markers_, 0.01, buffer_.data() + buffered_);
    buffered_ += fb;
    ++frames_;
    if (frames_ - frames_written_ >= flush_every_) flush();
}

void C3dStreamWriter::widen(const MarkerLayout& layout) {
    if (fd_ < 0) throw Error("C3D stream writer: widen on a closed writer");
    const int n = layout.size();
    bool extends = n > markers_;
    for (int i = 0; extends && i < markers_; ++i) extends = layout[i].name == layout_[i].name;
    if (!extends) throw Error("C3D stream writer: the new layout does not extend the file's " + std::to_string(markers_) + " points");
    flush();
    HeadOffsets offs;
    const std::string head = stream_head(layout, rate_hz_, first_frame_, units_, start_, &offs);
    // The frames on disk are copied into a new file with the new points occluded; the old one
    // stays whole until the rename.
    const std::filesystem::path tmp = path_.string() + ".tmp";
    const int in = ::open(path_.c_str(), O_RDONLY | O_CLOEXEC);
    if (in < 0) throw IoError(path_, std::string("cannot reopen to add points: ") + std::strerror(errno));
    const int out = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    if (out < 0) {
        const int e = errno;
        ::close(in);
        throw IoError(tmp, std::string("cannot create: ") + std::strerror(e));
    }
    const std::size_t old_fb = static_cast<std::size_t>(markers_) * 16, new_fb = static_cast<std::size_t>(n) * 16;
    const std::int64_t new_data = static_cast<std::int64_t>(offs.data_offset);
    try {
        pwrite_all(out, head.data(), head.size(), 0, tmp);
        constexpr std::int64_t chunk = 1024;
        std::vector<unsigned char> src(static_cast<std::size_t>(chunk) * old_fb), dst(static_cast<std::size_t>(chunk) * new_fb);
        const MarkerFrame none(n - markers_);  // all occluded
        for (std::int64_t f0 = 0; f0 < frames_written_; f0 += chunk) {
            const std::int64_t k = std::min(chunk, frames_written_ - f0);
            const std::size_t bytes = static_cast<std::size_t>(k) * old_fb;
            std::size_t got = 0;
            while (got < bytes) {
                const ssize_t r = ::pread(in, src.data() + got, bytes - got,
                                          static_cast<off_t>(data_offset_ + f0 * static_cast<std::int64_t>(old_fb)) + static_cast<off_t>(got));
                if (r < 0 && errno == EINTR) continue;
                if (r <= 0) throw IoError(path_, r < 0 ? std::string("read failed: ") + std::strerror(errno) : "cut short while adding points");
                got += static_cast<std::size_t>(r);
            }
            for (std::int64_t i = 0; i < k; ++i) {
                unsigned char* d = dst.data() + static_cast<std::size_t>(i) * new_fb;
                std::memcpy(d, src.data() + static_cast<std::size_t>(i) * old_fb, old_fb);
                encode_points(none, n - markers_, 0.01, d + old_fb);
            }
            pwrite_all(out, dst.data(), static_cast<std::size_t>(k) * new_fb, new_data + f0 * static_cast<std::int64_t>(new_fb), tmp);
        }
    } catch (...) {
        ::close(in);
        ::close(out);
        ::unlink(tmp.c_str());
        throw;
    }
    ::close(in);
    const int old_fd = fd_;
    const auto old_state = std::make_tuple(markers_, data_offset_, off_point_frames_, off_long_frames_, off_trial_end_);
    fd_ = out;
    markers_ = n;
    data_offset_ = new_data;
    off_point_frames_ = static_cast<std::int64_t>(offs.point_frames);
    off_long_frames_ = offs.long_frames ? static_cast<std::int64_t>(offs.long_frames) : -1;
    off_trial_end_ = static_cast<std::int64_t>(offs.trial_end);
    try {
        write_counts();
        if (::rename(tmp.c_str(), path_.c_str()) != 0) throw IoError(path_, std::string("cannot replace: ") + std::strerror(errno));
    } catch (...) {
        ::close(out);
        ::unlink(tmp.c_str());
        fd_ = old_fd;
        std::tie(markers_, data_offset_, off_point_frames_, off_long_frames_, off_trial_end_) = old_state;
        throw;
    }
    ::close(old_fd);
    layout_ = layout;
    buffer_.assign(static_cast<std::size_t>(flush_every_) * new_fb, 0);
    buffered_ = 0;
}

void C3dStreamWriter::write_counts() {
    // Header word 5, POINT:FRAMES (16-bit, saturated), POINT:LONG_FRAMES, TRIAL:ACTUAL_END_FIELD.
    const std::int64_t n = frames_written_;
    const std::int64_t last = first_frame_ + std::max<std::int64_t>(n, 1) - 1;
    std::string s(4, '\0');
    put_u16(s, 0, static_cast<std::uint16_t>(std::min<std::int64_t>(n > 0 ? last : first_frame_ - 1, 65535)));
    pwrite_all(fd_, s.data(), 2, 8, path_);
    put_u16(s, 0, static_cast<std::uint16_t>(std::min<std::int64_t>(n, 65535)));
    pwrite_all(fd_, s.data(), 2, off_point_frames_, path_);
    if (off_long_frames_ >= 0) {
        put_f32(s, 0, static_cast<float>(n));
        pwrite_all(fd_, s.data(), 4, off_long_frames_, path_);
    }
    put_u16(s, 0, static_cast<std::uint16_t>(last & 0xffff));
    put_u16(s, 2, static_cast<std::uint16_t>((last >> 16) & 0xffff));
    pwrite_all(fd_, s.data(), 4, off_trial_end_, path_);
}

void C3dStreamWriter::flush() {
    if (fd_ < 0) return;
    if (buffered_ > 0) {
        const std::int64_t at = data_offset_ + frames_written_ * static_cast<std::int64_t>(markers_) * 16;
        pwrite_all(fd_, buffer_.data(), buffered_, at, path_);
        frames_written_ = frames_;
        buffered_ = 0;
    }
    // Counts go after the data they describe, so a reader never sees frames that are not there.
    write_counts();
}

void C3dStreamWriter::close() {
    if (fd_ < 0) return;
    try {
        flush();
        const std::int64_t end = data_offset_ + frames_written_ * static_cast<std::int64_t>(markers_) * 16;
        const std::int64_t padded = (end + static_cast<std::int64_t>(kBlock) - 1) / static_cast<std::int64_t>(kBlock) *
                                    static_cast<std::int64_t>(kBlock);
        if (padded > end) {
            std::vector<char> zeros(static_cast<std::size_t>(padded - end), 0);
            pwrite_all(fd_, zeros.data(), zeros.size(), end, path_);
        }
    } catch (...) {
        ::close(fd_);
        fd_ = -1;
        throw;
    }
    const int rc = ::close(fd_);
    fd_ = -1;
    if (rc != 0) throw IoError(path_, std::string("close failed: ") + std::strerror(errno));
}

}  // namespace mofrag::replay
