// The camera's noise estimated from the data: known Gaussian noise on still and moving
// markers, and the offline cleaner reporting what it used.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "clean/noise_estimate.h"

namespace mofrag::clean {
namespace {

// 40 markers at 100 Hz: half still, half moving as speech does (a few mm at 2–6 Hz).
Take noisy_take(double sigma_mm, int frames, std::uint64_t seed) {
    std::mt19937_64 rng(seed);
    std::normal_distribution<double> g(0, sigma_mm);
    Take t;
    std::vector<MarkerInfo> infos;
    for (int i = 0; i < 40; ++i) {
        MarkerInfo m;
        m.name = "m" + std::to_string(i);
        infos.push_back(m);
    }
    t.layout = MarkerLayout(infos);
    t.rate_hz = 100;
    for (int k = 0; k < frames; ++k) {
        MarkerFrame f(40);
        const double s = k / 100.0;
        for (int i = 0; i < 40; ++i) {
            Eigen::Vector3d p(10.0 * i, 5.0 * (i % 7), 3.0 * (i % 5));
            if (i % 2) p += Eigen::Vector3d(4 * std::sin(2 * M_PI * (2 + i % 5) * s), 3 * std::cos(2 * M_PI * 3 * s + i), 0);
            f.P.row(i) = (p + Eigen::Vector3d(g(rng), g(rng), g(rng))).transpose();
            f.state[static_cast<size_t>(i)] = SampleState::Measured;
        }
        f.index = k;
        t.frames.push_back(std::move(f));
    }
    return t;
}

TEST(NoiseEstimate, FindsTheCameraNoiseUnderSpeechLikeMotion) {
    for (double sigma : {0.04, 0.2, 0.3}) {
        const Take t = noisy_take(sigma, 600, 3);
        const std::optional<double> e = measurement_sigma_estimate(t);
        ASSERT_TRUE(e.has_value()) << sigma;
        EXPECT_NEAR(*e, sigma, 0.1 * sigma) << sigma;
        // Online, frame by frame, the same.
        NoiseEstimator online(40);
        EXPECT_FALSE(online.sigma_mm().has_value());
        for (const MarkerFrame& f : t.frames) online.add(f);
        ASSERT_TRUE(online.sigma_mm().has_value());
        EXPECT_NEAR(*online.sigma_mm(), *e, 1e-9) << sigma;
    }
}

TEST(NoiseEstimate, GapsAndRefusedSamplesBreakTheRuns) {
    Take t = noisy_take(0.1, 400, 5);
    // Every fifth sample occluded and a 30 mm spike on every seventh of another marker: the
    // estimate is the noise's, not the gaps' nor the spikes'.
    std::vector<char> skip(40, 0);
    NoiseEstimator e(40);
    for (size_t k = 0; k < t.frames.size(); ++k) {
        MarkerFrame& f = t.frames[k];
        if (k % 5 == 0) f.state[3] = SampleState::Occluded;
        skip[7] = k % 7 == 0;
        if (skip[7]) f.P(7, 0) += 30;
        e.add(f, &skip);
    }
    ASSERT_TRUE(e.sigma_mm().has_value());
    EXPECT_NEAR(*e.sigma_mm(), 0.1, 0.01);
}

}  // namespace
}  // namespace mofrag::clean
