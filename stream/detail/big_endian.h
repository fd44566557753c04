#pragma once
// Big-endian 32-bit numbers into a byte buffer, as Live Link Face packets and OSC carry them.
#include <cmath>
#include <cstdint>
#include <cstring>

namespace mofrag::stream {

/// Writes `v` big-endian at `p`; returns the byte after it.
inline std::uint8_t* put_u32(std::uint8_t* p, std::uint32_t v) noexcept {
    p[0] = static_cast<std::uint8_t>(v >> 24);
    p[1] = static_cast<std::uint8_t>(v >> 16);
    p[2] = static_cast<std::uint8_t>(v >> 8);
    p[3] = static_cast<std::uint8_t>(v);
    return p + 4;
}

/// Writes `f` as a big-endian IEEE float (a NaN or infinity as 0); returns the byte after it.
inline std::uint8_t* put_f32(std::uint8_t* p, float f) noexcept {
    if (!std::isfinite(f)) f = 0;
    std::uint32_t v;
    std::memcpy(&v, &f, 4);
    return put_u32(p, v);
}

}  // namespace mofrag::stream
