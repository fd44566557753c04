#include "synth/blend.h"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace mofrag::synth {

std::string_view blend_name(BlendKind k) {
    switch (k) {
        case BlendKind::Linear: return "linear";
        case BlendKind::Smoothstep: return "smoothstep";
        case BlendKind::Cosine: return "cosine";
        case BlendKind::Exponential: return "exponential";
    }
    return "linear";
}

std::optional<BlendKind> blend_from_name(std::string_view name) {
    for (auto k : {BlendKind::Linear, BlendKind::Smoothstep, BlendKind::Cosine, BlendKind::Exponential})
        if (blend_name(k) == name) return k;
    return std::nullopt;
}

double blend_weight(BlendKind kind, double u, double decay) noexcept {
    u = std::clamp(u, 0.0, 1.0);
    switch (kind) {
        case BlendKind::Linear: return u;
        case BlendKind::Smoothstep: return u * u * (3 - 2 * u);
        case BlendKind::Cosine: return 0.5 * (1 - std::cos(std::numbers::pi * u));
        case BlendKind::Exponential: {
            const double l = decay > 0 ? decay : 5.0;
            const double end = std::exp(-l);
            const double outgoing = (std::exp(-l * u) - end) / (1 - end);
            return std::clamp(1 - outgoing, 0.0, 1.0);
        }
    }
    return u;
}

}  // namespace mofrag::synth
