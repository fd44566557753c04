#pragma once
// Open Sound Control 1.0 messages for a puppet's face (docs/puppet-outputs.md lists
// the addresses): one float message per ARKit shape, `/mofrag/face/<Name> f`, then
// `/mofrag/head/rotation fff` (yaw, pitch, roll, rad), `/mofrag/head/translation fff` (mm),
// `/mofrag/eye/left fff` and `/mofrag/eye/right fff` (yaw, pitch, roll, rad), and
// `/mofrag/frame i` (the source's frame number) — sent either as one bundle per frame or as
// one datagram per message.
#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "core/arkit.h"

namespace mofrag::stream {

/// Messages of one frame: 52 shapes + head rotation + head translation + 2 eyes + frame.
constexpr int kOscMessagesPerFrame = kArkitShapeCount + 5;

/// Encodes a frame's OSC messages with addresses under `prefix` ("/mofrag"). Buffers are sized
/// at construction; encoding never allocates.
class OscFaceEncoder {
public:
    explicit OscFaceEncoder(std::string prefix = "/mofrag");
    /// The address of message k (0 ≤ k < kOscMessagesPerFrame) of a frame.
    const std::string& address(int k) const { return addresses_[static_cast<size_t>(k)]; }
    /// Writes message k of frame `w` into `out`; returns its bytes, 0 if `out` is too small.
    std::size_t message(const FaceWeights& w, int k, std::span<std::uint8_t> out) const noexcept;
    /// Writes the whole frame as one `#bundle` with the time tag "immediately"; returns its
    /// bytes, 0 if `out` is too small.
    std::size_t bundle(const FaceWeights& w, std::span<std::uint8_t> out) const noexcept;
    /// Bytes of the largest message and of a frame's bundle.
    std::size_t max_message_size() const { return max_message_; }
    std::size_t bundle_size() const { return bundle_size_; }

private:
    std::vector<std::string> addresses_;
    std::size_t max_message_ = 0, bundle_size_ = 0;
};

}  // namespace mofrag::stream
