#include "stream/osc.h"

#include "stream/detail/big_endian.h"

#include <cmath>
#include <cstring>

namespace mofrag::stream {

namespace {

// OSC 1.0: strings are NUL-terminated and padded with NULs to a multiple of 4 bytes; numbers
// are 32-bit big-endian.
std::size_t padded(std::size_t n) { return (n + 4) & ~std::size_t{3}; }


std::uint8_t* put_string(std::uint8_t* p, const char* s, std::size_t n) noexcept {
    const std::size_t total = padded(n);
    std::memcpy(p, s, n);
    std::memset(p + n, 0, total - n);
    return p + total;
}

// Type tags and argument bytes of message k.
const char* type_tags(int k) {
    if (k < kArkitShapeCount) return ",f";
    if (k < kArkitShapeCount + 4) return ",fff";
    return ",i";
}

std::size_t argument_bytes(int k) {
    if (k < kArkitShapeCount) return 4;
    if (k < kArkitShapeCount + 4) return 12;
    return 4;
}

}  // namespace

OscFaceEncoder::OscFaceEncoder(std::string prefix) {
    while (!prefix.empty() && prefix.back() == '/') prefix.pop_back();
    for (auto name : kArkitShapeNames) addresses_.push_back(prefix + "/face/" + std::string(name));
    addresses_.push_back(prefix + "/head/rotation");
    addresses_.push_back(prefix + "/head/translation");
    addresses_.push_back(prefix + "/eye/left");
    addresses_.push_back(prefix + "/eye/right");
    addresses_.push_back(prefix + "/frame");
    bundle_size_ = 8 + 8;  // "#bundle\0" and the time tag
    for (int k = 0; k < kOscMessagesPerFrame; ++k) {
        const std::size_t n = padded(addresses_[static_cast<size_t>(k)].size()) + padded(std::strlen(type_tags(k))) + argument_bytes(k);
        if (n > max_message_) max_message_ = n;
        bundle_size_ += 4 + n;
    }
}

std::size_t OscFaceEncoder::message(const FaceWeights& w, int k, std::span<std::uint8_t> out) const noexcept {
    if (k < 0 || k >= kOscMessagesPerFrame) return 0;
    const std::string& a = addresses_[static_cast<size_t>(k)];
    const char* tags = type_tags(k);
    const std::size_t n = padded(a.size()) + padded(std::strlen(tags)) + argument_bytes(k);
    if (out.size() < n) return 0;
    std::uint8_t* p = put_string(out.data(), a.data(), a.size());
    p = put_string(p, tags, std::strlen(tags));
    auto put3 = [&](const Eigen::Vector3d& v) {
        for (int i = 0; i < 3; ++i) p = put_f32(p, static_cast<float>(v[i]));
    };
    if (k < kArkitShapeCount) {
        p = put_f32(p, w.shapes[static_cast<size_t>(k)]);
    } else if (k == kArkitShapeCount) {
        put3(w.head_ypr_rad);
    } else if (k == kArkitShapeCount + 1) {
        put3(w.head_translation_mm);
    } else if (k == kArkitShapeCount + 2) {
        put3(w.left_eye_ypr_rad);
    } else if (k == kArkitShapeCount + 3) {
        put3(w.right_eye_ypr_rad);
    } else {
        p = put_u32(p, static_cast<std::uint32_t>(static_cast<std::int32_t>(w.frame)));
    }
    return static_cast<std::size_t>(p - out.data());
}

std::size_t OscFaceEncoder::bundle(const FaceWeights& w, std::span<std::uint8_t> out) const noexcept {
    if (out.size() < bundle_size_) return 0;
    std::uint8_t* p = put_string(out.data(), "#bundle", 7);
    p = put_u32(p, 0);  // time tag 0x00000000_00000001: "immediately"
    p = put_u32(p, 1);
    for (int k = 0; k < kOscMessagesPerFrame; ++k) {
        std::uint8_t* size_at = p;
        const std::size_t n = message(w, k, std::span<std::uint8_t>(p + 4, out.data() + out.size()));
        put_u32(size_at, static_cast<std::uint32_t>(n));
        p += 4 + n;
    }
    return static_cast<std::size_t>(p - out.data());
}

}  // namespace mofrag::stream
