#pragma once
#include <Eigen/Core>
#include <string>

namespace mofrag::synth {

/// Options of inverse-multiquadric RBF resampling.
struct RbfOptions {
    /// Shape parameter c as a multiple of the smallest sample spacing h: φ(r) = 1/√(r² + c²).
    /// Each window tries shape, shape/2 and shape/4 and keeps the one with the smallest
    /// leave-one-out error (Rippa), so crowded or sharply turning samples stay well conditioned.
    double shape = 12.0;
    /// Samples per local system. Longer fragments are solved in overlapping windows of this
    /// many samples (queries use the window centred on them), so cost grows linearly.
    int window = 48;
    /// Samples of overlap on each side of a window's core (≥ 2).
    int margin = 8;
    bool valid(std::string* why) const;
};

/// Inverse-multiquadric RBF interpolation with a linear polynomial term of every column of
/// `values` over the sample times `t` (strictly increasing, s), queried at `query` (s):
/// f(x) = Σ_j w_j φ(|x − t_j|) + a + b x, with Σ w_j = Σ w_j t_j = 0. One LU factorisation
/// per window is shared by all columns. Queries outside [t.front(), t.back()] are clamped to
/// the ends (no extrapolation). values: #samples × D (e.g. D = 3·#markers, mm); returns
/// #query × D. Reproduces the samples exactly (to rounding) at query = t. Needs ≥ 1 sample.
Eigen::MatrixXd rbf_resample(const Eigen::VectorXd& t, const Eigen::MatrixXd& values,
                             const Eigen::VectorXd& query, const RbfOptions& options = {});

}  // namespace mofrag::synth
