#pragma once
// Live Link Face's UDP packet (version 6), as the iOS app sends one per frame to Unreal's
// Live Link: docs/puppet-outputs.md has the byte layout.
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>

#include "core/arkit.h"

namespace mofrag::stream {

constexpr std::uint8_t kLiveLinkPacketVersion = 6;

/// Who a packet says it comes from, and its frame rate.
struct LiveLinkIdentity {
    std::string device_id;        ///< the app sends its device's UUID (36 characters)
    std::string subject = "mofrag";  ///< the subject name Unreal lists
    std::int32_t rate_numerator = 60;  ///< frame rate = numerator / denominator, frames per second
    std::int32_t rate_denominator = 1;
    bool valid(std::string* why) const;  ///< false + reason: empty or over-long names, a rate ≤ 0
};

/// Bytes of a packet for `id`: 1 + 4 + |device_id| + 4 + |subject| + 16 + 1 + 61 × 4.
std::size_t live_link_packet_size(const LiveLinkIdentity& id);

/// Writes one frame's packet into `out` (at least live_link_packet_size(id) bytes) and returns
/// the bytes written, or 0 when `out` is too small. The frame time is w.time_s at the identity's
/// rate: the whole frame number and the fraction of a frame as the sub-frame. Values that are
/// not finite are sent as 0. Never allocates, never throws.
std::size_t write_live_link_packet(const FaceWeights& w, const LiveLinkIdentity& id, std::span<std::uint8_t> out) noexcept;

/// A frame rate as Live Link's numerator / denominator: whole rates as N/1, the NTSC rates
/// (23.976, 29.97, 59.94) as N×1000/1001, others to a thousandth of a frame per second.
/// rate_hz > 0.
std::pair<std::int32_t, std::int32_t> live_link_rate(double rate_hz);

/// A fresh random device id in the UUID form the app uses (8-4-4-4-12 upper-case hex digits).
std::string random_device_id();

}  // namespace mofrag::stream
