#pragma once
// Generated facial takes with known truth, for the cleaning tests: markers on a head-fixed
// face move with a known smooth motion, the whole head moves with a known rigid motion, and
// the measured take adds Gaussian noise, single-frame spikes and occlusion gaps.
#include <Eigen/Geometry>
#include <array>
#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "core/take.h"

namespace mofrag::test {

struct GroundTruthOptions {
    int face_markers = 30;       ///< moving face markers (names face01…)
    int stable_markers = 4;      ///< face markers that do not move on the head (forehead01…)
    int jig_markers = 6;         ///< rigid head markers (root-1…)
    int frames = 1000;
    double rate_hz = 100;
    double noise_mm = 0.3;       ///< per-axis Gaussian measurement noise, mm
    bool noisy_jig = true;       ///< false: jig and stable markers are measured exactly
    double face_amplitude_mm = 4;    ///< per-axis amplitude scale of the face motion, mm
    double face_max_hz = 2.0;        ///< highest frequency of the face motion, Hz
    double head_rotation_deg = 8;    ///< amplitude of each head rotation angle, degrees
    double head_translation_mm = 25; ///< amplitude of the head translation, mm
    double head_max_hz = 0.5;        ///< highest frequency of the head motion, Hz
    double spike_probability = 0.003;  ///< per measured sample
    double spike_min_mm = 5, spike_max_mm = 20;
    int gaps_per_marker = 2;     ///< occlusion gaps per face marker
    int gap_min = 3, gap_max = 40;  ///< gap lengths, frames
    unsigned seed = 1234;
};

struct GroundTruth {
    Take measured;     ///< what a camera system would give (capture space)
    Take truth;        ///< exact capture-space positions, every sample Measured
    Take local;        ///< exact positions in the head's own frame (pose applied = truth)
    std::vector<Eigen::Isometry3d> pose;       ///< per frame: head → capture
    std::vector<std::vector<char>> spike;      ///< [frame][marker]: sample is a spike
    std::vector<int> jig, stable, face;        ///< rows
};

namespace detail {
struct Sinusoids {
    std::vector<double> amp, hz, phase;
    double operator()(double t) const {
        double s = 0;
        for (size_t i = 0; i < amp.size(); ++i) s += amp[i] * std::sin(2 * M_PI * hz[i] * t + phase[i]);
        return s;
    }
};
inline Sinusoids random_sinusoids(std::mt19937& rng, int count, double amp, double min_hz, double max_hz) {
    std::uniform_real_distribution<double> u(0, 1);
    Sinusoids s;
    for (int i = 0; i < count; ++i) {
        s.amp.push_back(amp * (0.3 + 0.7 * u(rng)) / count);
        s.hz.push_back(min_hz + (max_hz - min_hz) * u(rng));
        s.phase.push_back(2 * M_PI * u(rng));
    }
    return s;
}
}  // namespace detail

/// The default motion and noise with no spikes and no occlusion gaps.
inline GroundTruthOptions without_spikes_or_gaps() {
    GroundTruthOptions o;
    o.spike_probability = 0;
    o.gaps_per_marker = 0;
    return o;
}

/// Generates a take; deterministic for a given seed.
inline GroundTruth make_ground_truth(const GroundTruthOptions& o = {}) {
    std::mt19937 rng(o.seed);
    std::uniform_real_distribution<double> u(0, 1);
    std::normal_distribution<double> gauss(0, 1);
    GroundTruth g;
    std::vector<MarkerInfo> infos;
    std::vector<Eigen::Vector3d> base;
    // Head frame: x right, y up, z forward; origin at the head centre.
    for (int j = 0; j < o.jig_markers; ++j) {
        const double a = 2 * M_PI * j / std::max(1, o.jig_markers);
        infos.push_back({"root-" + std::to_string(j + 1), MarkerGroup::Jig, {}});
        base.emplace_back(90 * std::cos(a), 110 + 25 * std::sin(a) + (j % 2) * 15, 60 + 30 * std::sin(a));
        g.jig.push_back(static_cast<int>(infos.size()) - 1);
    }
    for (int j = 0; j < o.stable_markers; ++j) {
        infos.push_back({"forehead" + std::to_string(j + 1), MarkerGroup::Forehead, {}});
        base.emplace_back(-45 + 30 * j, 70 + 5 * (j % 2), 85 - std::abs(j - 1.5) * 5);
        g.stable.push_back(static_cast<int>(infos.size()) - 1);
    }
    for (int j = 0; j < o.face_markers; ++j) {
        const double ax = -1 + 2 * u(rng), ay = -1 + 2 * u(rng);
        infos.push_back({"face" + std::to_string(j + 1), MarkerGroup::Cheek, {}});
        base.emplace_back(60 * ax, -70 + 110 * (ay + 1) / 2 - 40, 90 - 25 * ax * ax);
        g.face.push_back(static_cast<int>(infos.size()) - 1);
    }
    const int M = static_cast<int>(infos.size());
    // Face motion: a few shared "expression" signals with per-marker loadings (faces move in
    // a low-dimensional way) plus a small independent part per marker.
    constexpr int kLatent = 5;
    std::vector<detail::Sinusoids> latent;
    for (int k = 0; k < kLatent; ++k) latent.push_back(detail::random_sinusoids(rng, 3, 2.0, 0.2, o.face_max_hz));
    std::vector<Eigen::Matrix<double, 3, kLatent>> loading(static_cast<size_t>(M), Eigen::Matrix<double, 3, kLatent>::Zero());
    std::vector<std::array<detail::Sinusoids, 3>> motion(static_cast<size_t>(M));
    for (int f : g.face) {
        for (int r = 0; r < 3; ++r)
            for (int k = 0; k < kLatent; ++k)
                loading[static_cast<size_t>(f)](r, k) = o.face_amplitude_mm * gauss(rng) / std::sqrt(kLatent);
        for (int k = 0; k < 3; ++k)
            motion[static_cast<size_t>(f)][static_cast<size_t>(k)] =
                detail::random_sinusoids(rng, 2, 0.3 * o.face_amplitude_mm, 0.2, o.face_max_hz);
    }
    std::array<detail::Sinusoids, 6> head;
    for (int k = 0; k < 3; ++k)
        head[static_cast<size_t>(k)] = detail::random_sinusoids(rng, 2, o.head_rotation_deg * M_PI / 180 * 2, 0.05, o.head_max_hz);
    for (int k = 3; k < 6; ++k)
        head[static_cast<size_t>(k)] = detail::random_sinusoids(rng, 2, o.head_translation_mm * 2, 0.05, o.head_max_hz);

    MarkerLayout layout(infos);
    for (Take* t : {&g.measured, &g.truth, &g.local}) {
        t->layout = layout;
        t->rate_hz = o.rate_hz;
        t->frames.reserve(static_cast<size_t>(o.frames));
    }
    g.spike.assign(static_cast<size_t>(o.frames), std::vector<char>(static_cast<size_t>(M), 0));
    for (int t = 0; t < o.frames; ++t) {
        const double ts = t / o.rate_hz;
        Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
        T.linear() = (Eigen::AngleAxisd(head[1](ts), Eigen::Vector3d::UnitY()) *
                      Eigen::AngleAxisd(head[0](ts), Eigen::Vector3d::UnitX()) *
                      Eigen::AngleAxisd(head[2](ts), Eigen::Vector3d::UnitZ()))
                         .toRotationMatrix();
        T.translation() = Eigen::Vector3d(head[3](ts), 1600 + head[4](ts), 300 + head[5](ts));
        g.pose.push_back(T);
        MarkerFrame loc(M), tru(M), mea(M);
        for (MarkerFrame* f : {&loc, &tru, &mea}) {
            f->index = t;
            f->source_time_s = f->receive_time_s = ts;
        }
        Eigen::Matrix<double, kLatent, 1> lat;
        for (int k = 0; k < kLatent; ++k) lat(k) = latent[static_cast<size_t>(k)](ts);
        for (int i = 0; i < M; ++i) {
            Eigen::Vector3d p = base[static_cast<size_t>(i)] + loading[static_cast<size_t>(i)] * lat;
            for (int k = 0; k < 3; ++k)
                if (!motion[static_cast<size_t>(i)][static_cast<size_t>(k)].amp.empty())
                    p[k] += motion[static_cast<size_t>(i)][static_cast<size_t>(k)](ts);
            loc.set(i, p);
            const Eigen::Vector3d c = T * p;
            tru.set(i, c);
            const bool rigid_row = i < o.jig_markers + o.stable_markers;
            Eigen::Vector3d m = c;
            if (o.noisy_jig || !rigid_row)
                m += o.noise_mm * Eigen::Vector3d(gauss(rng), gauss(rng), gauss(rng));
            mea.set(i, m);
        }
        g.local.frames.push_back(std::move(loc));
        g.truth.frames.push_back(std::move(tru));
        g.measured.frames.push_back(std::move(mea));
    }
    // Occlusion gaps on the face markers (away from the first frames).
    for (int f : g.face) {
        for (int k = 0; k < o.gaps_per_marker; ++k) {
            const int len = o.gap_min + static_cast<int>(u(rng) * (o.gap_max - o.gap_min + 1));
            const int start = 20 + static_cast<int>(u(rng) * std::max(1, o.frames - 40 - len));
            for (int t = start; t < std::min(o.frames, start + len); ++t)
                g.measured.frames[static_cast<size_t>(t)].state[static_cast<size_t>(f)] = SampleState::Occluded;
        }
    }
    // Spikes: a measured sample replaced by a point 5–20 mm away (ghost / swap).
    for (int t = 1; t < o.frames; ++t)
        for (int i = 0; i < M; ++i) {
            MarkerFrame& fr = g.measured.frames[static_cast<size_t>(t)];
            if (fr.state[static_cast<size_t>(i)] != SampleState::Measured) continue;
            if (g.spike[static_cast<size_t>(t - 1)][static_cast<size_t>(i)]) continue;
            if (u(rng) >= o.spike_probability) continue;
            Eigen::Vector3d d(gauss(rng), gauss(rng), gauss(rng));
            d.normalize();
            const double mag = o.spike_min_mm + (o.spike_max_mm - o.spike_min_mm) * u(rng);
            fr.P.row(i) += (mag * d).transpose();
            g.spike[static_cast<size_t>(t)][static_cast<size_t>(i)] = 1;
        }
    return g;
}

}  // namespace mofrag::test
