#include "stream/live_link_packet.h"

#include "stream/detail/big_endian.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <random>

namespace mofrag::stream {

namespace {

// Live Link reads the packet through a byte-swapping archive: every number is big-endian
// (stream/detail/big_endian.h).

std::uint8_t* put_string(std::uint8_t* p, const std::string& s) noexcept {
    p = put_u32(p, static_cast<std::uint32_t>(s.size()));
    std::memcpy(p, s.data(), s.size());
    return p + s.size();
}

constexpr std::size_t kMaxNameBytes = 255;

}  // namespace

bool LiveLinkIdentity::valid(std::string* why) const {
    auto fail = [&](const std::string& m) {
        if (why) *why = m;
        return false;
    };
    if (device_id.empty() || device_id.size() > kMaxNameBytes) return fail("the Live Link device id must have 1 to 255 bytes");
    if (subject.empty() || subject.size() > kMaxNameBytes) return fail("the Live Link subject name must have 1 to 255 bytes");
    if (rate_numerator <= 0 || rate_denominator <= 0) return fail("the Live Link frame rate must be positive");
    return true;
}

std::size_t live_link_packet_size(const LiveLinkIdentity& id) {
    return 1 + 4 + id.device_id.size() + 4 + id.subject.size() + 16 + 1 + 4 * kLiveLinkValueCount;
}

std::size_t write_live_link_packet(const FaceWeights& w, const LiveLinkIdentity& id, std::span<std::uint8_t> out) noexcept {
    const std::size_t n = live_link_packet_size(id);
    if (out.size() < n) return 0;
    std::uint8_t* p = out.data();
    *p++ = kLiveLinkPacketVersion;
    p = put_string(p, id.device_id);
    p = put_string(p, id.subject);
    const double frames = std::isfinite(w.time_s) ? w.time_s * id.rate_numerator / id.rate_denominator : 0.0;
    // A time on the frame grid (k / rate) can land a rounding error below frame k: within a
    // millionth of a frame it is that frame, not frame k − 1 with a sub-frame of 0.999999.
    double whole = std::floor(frames + 1e-6);
    double sub = std::max(0.0, frames - whole);
    if (whole < 0 || whole > 2147483647.0) whole = 0, sub = 0;
    p = put_u32(p, static_cast<std::uint32_t>(static_cast<std::int32_t>(whole)));
    p = put_f32(p, static_cast<float>(sub));
    p = put_u32(p, static_cast<std::uint32_t>(id.rate_numerator));
    p = put_u32(p, static_cast<std::uint32_t>(id.rate_denominator));
    *p++ = static_cast<std::uint8_t>(kLiveLinkValueCount);
    for (float v : live_link_values(w)) p = put_f32(p, v);
    return static_cast<std::size_t>(p - out.data());
}

std::pair<std::int32_t, std::int32_t> live_link_rate(double rate_hz) {
    const double whole = std::round(rate_hz);
    if (std::abs(rate_hz - whole) < 1e-6) return {static_cast<std::int32_t>(whole), 1};
    const double ntsc = std::round(rate_hz * 1.001);
    if (std::abs(rate_hz - ntsc / 1.001) < 5e-3) return {static_cast<std::int32_t>(ntsc * 1000), 1001};
    return {static_cast<std::int32_t>(std::round(rate_hz * 1000)), 1000};
}

std::string random_device_id() {
    std::random_device rd;
    std::mt19937_64 gen((static_cast<std::uint64_t>(rd()) << 32) ^ rd());
    const std::uint64_t a = gen(), b = gen();
    char buf[40];
    std::snprintf(buf, sizeof buf, "%08X-%04X-%04X-%04X-%012llX", static_cast<unsigned>(a >> 32),
                  static_cast<unsigned>((a >> 16) & 0xffff), static_cast<unsigned>(a & 0xffff),
                  static_cast<unsigned>(b >> 48), static_cast<unsigned long long>(b & 0xffffffffffffULL));
    return buf;
}

}  // namespace mofrag::stream
