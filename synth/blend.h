#pragma once
#include <optional>
#include <string>
#include <string_view>

namespace mofrag::synth {

/// Cross-fade weighting g(u) for u in [0, 1] across a join: g(0) = 0 (all outgoing unit),
/// g(1) = 1 (all incoming unit), monotone, continuous.
enum class BlendKind {
    Linear,       ///< g = u
    Smoothstep,   ///< g = 3u² − 2u³ (zero slope at both ends)
    Cosine,       ///< g = (1 − cos πu) / 2
    Exponential,  ///< outgoing weight decays as e^(−λu), rescaled to reach 0 at u = 1
};

/// "linear", "smoothstep", "cosine", "exponential".
std::string_view blend_name(BlendKind k);
/// Inverse of blend_name; std::nullopt for an unknown name.
std::optional<BlendKind> blend_from_name(std::string_view name);

/// Weight of the incoming unit at u (clamped to [0, 1]). `decay` is λ for Exponential (> 0).
double blend_weight(BlendKind kind, double u, double decay = 5.0) noexcept;

}  // namespace mofrag::synth
