// Kalman filter, gate, online gap prediction and the offline RTS smoother against generated
// ground truth (tests/clean/ground_truth.h).
#include <gtest/gtest.h>

#include <cmath>
#include <iostream>
#include <random>

#include "clean/clean.h"
#include "clean/kalman_filter.h"
#include "tests/clean/ground_truth.h"

namespace mofrag::clean {
namespace {

using test::GroundTruth;
using test::GroundTruthOptions;
using test::make_ground_truth;

// RMS of the 3-D error over samples that were measured, not spikes, and have a position in
// `est` (the raw error uses the measured take itself).
struct Rmse {
    double raw = 0, est = 0;
    long n = 0;
};

Rmse rmse_vs_truth(const GroundTruth& g, const std::vector<MarkerFrame>& est, int skip_first = 10) {
    Rmse r;
    double sr = 0, se = 0;
    for (size_t t = static_cast<size_t>(skip_first); t < g.truth.frames.size(); ++t)
        for (int i = 0; i < g.truth.marker_count(); ++i) {
            const auto& m = g.measured.frames[t];
            if (m.state[static_cast<size_t>(i)] != SampleState::Measured || g.spike[t][static_cast<size_t>(i)]) continue;
            if (!has_position(est[t].state[static_cast<size_t>(i)])) continue;
            const Eigen::RowVector3d tr = g.truth.frames[t].P.row(i);
            sr += (m.P.row(i) - tr).squaredNorm();
            se += (est[t].P.row(i) - tr).squaredNorm();
            ++r.n;
        }
    r.raw = std::sqrt(sr / std::max(1L, r.n));
    r.est = std::sqrt(se / std::max(1L, r.n));
    return r;
}

std::vector<MarkerFrame> run_online(const GroundTruth& g, const KalmanOptions& o, FilterBank* bank_out = nullptr,
                                    std::vector<MarkerFrame>* lagged = nullptr) {
    const int M = g.measured.marker_count();
    FilterBank bank(M, o);
    std::vector<MarkerFrame> out;
    MarkerFrame f(M), l(M);
    Eigen::VectorXf innov(M);
    for (const auto& in : g.measured.frames) {
        bank.update(in, 1.0 / g.measured.rate_hz, &f, &innov);
        out.push_back(f);
        if (lagged) {
            bank.lagged(&l);
            lagged->push_back(l);
        }
    }
    if (bank_out) *bank_out = bank;
    return out;
}

TEST(CleanFilter, OptionsRejectBadValues) {
    KalmanOptions o;
    std::string why;
    EXPECT_TRUE(o.valid(&why)) << why;
    o.measurement_sigma_mm = 0;
    EXPECT_FALSE(o.valid(&why));
    EXPECT_NE(why.find("measurement_sigma_mm"), std::string::npos);
    o = {};
    o.process_noise = std::nan("");
    EXPECT_FALSE(o.valid(&why));
    o = {};
    o.fixed_lag_frames = 1000;
    EXPECT_FALSE(o.valid(&why));
    o = {};
    o.gate_sigmas = 1;
    EXPECT_FALSE(o.valid(&why));
}

// Slow, smooth motion (head ≤ 0.2 Hz, face ≤ 0.4 Hz): the regime where a zero-delay
// filter can remove most of the noise.
GroundTruthOptions slow_motion() {
    GroundTruthOptions go;
    go.head_max_hz = 0.2;
    go.head_translation_mm = 10;
    go.head_rotation_deg = 4;
    go.face_max_hz = 0.4;
    go.face_amplitude_mm = 3;
    return go;
}

// Online output, zero added delay: RMSE at least 50 % below the raw noise on slow motion
// (process noise 200 mm²/s³).
TEST(CleanFilter, OnlineHalvesRmseOnSlowMotion) {
    const GroundTruth g = make_ground_truth(slow_motion());
    KalmanOptions o;
    o.process_noise = 200;
    const Rmse r = rmse_vs_truth(g, run_online(g, o));
    std::cout << "[ measure  ] slow motion, online CV q=200: raw RMSE " << r.raw << " mm, filtered " << r.est
              << " mm (" << 100 * (1 - r.est / r.raw) << " % lower), n=" << r.n << "\n";
    EXPECT_LT(r.est, 0.5 * r.raw);
}

// Speech-rate motion (face up to 2 Hz, head up to 0.5 Hz) with the default options: a
// zero-delay filter trades lag against noise; it still removes about a third of it.
TEST(CleanFilter, OnlineReducesRmseOnSpeechRateMotion) {
    const GroundTruth g = make_ground_truth();
    const Rmse cv = rmse_vs_truth(g, run_online(g, KalmanOptions{}));
    KalmanOptions ca;
    ca.model = MotionModel::ConstantAcceleration;
    ca.process_noise = 1.0e6;
    const Rmse a = rmse_vs_truth(g, run_online(g, ca));
    std::cout << "[ measure  ] speech-rate motion, online CV (default q=2000): raw RMSE " << cv.raw << " mm, filtered "
              << cv.est << " mm (" << 100 * (1 - cv.est / cv.raw) << " % lower); CA q=1e6: " << a.est << " mm ("
              << 100 * (1 - a.est / a.raw) << " % lower)\n";
    EXPECT_LT(cv.est, 0.75 * cv.raw);
    EXPECT_LT(a.est, 0.8 * a.raw);
}

TEST(CleanFilter, FixedLagBeatsOnline) {
    const GroundTruth g = make_ground_truth();
    KalmanOptions o;
    o.fixed_lag_frames = 8;
    std::vector<MarkerFrame> lagged;
    const auto est = run_online(g, o, nullptr, &lagged);
    // lagged[t] estimates frame t - lag.
    std::vector<MarkerFrame> aligned(est.size(), MarkerFrame(g.measured.marker_count()));
    for (size_t t = 8; t < lagged.size(); ++t) aligned[t - 8] = lagged[t];
    const Rmse on = rmse_vs_truth(g, est), fl = rmse_vs_truth(g, aligned);
    std::cout << "[ measure  ] fixed lag 8: " << fl.est << " mm vs online " << on.est << " mm (raw " << fl.raw << ")\n";
    EXPECT_LT(fl.est, on.est);
    EXPECT_LT(fl.est, 0.4 * fl.raw);
}

// Offline Rauch–Tung–Striebel: RMSE at least 70 % below the raw noise, on slow motion
// (constant velocity, q = 200) and at speech rate with the cleaner's own smoother defaults
// (constant acceleration), both through filter_take and through clean() (jig markers with
// their own process noise).
TEST(CleanFilter, RtsSmootherCutsRmseBy70Percent) {
    const GroundTruth slow = make_ground_truth(slow_motion());
    Take t = slow.measured;
    KalmanOptions o;
    o.process_noise = 200;
    filter_take(t, o, true);
    const Rmse r = rmse_vs_truth(slow, t.frames);
    const GroundTruth fast = make_ground_truth();
    Take f = fast.measured;
    filter_take(f, rts_kalman_defaults(), true);
    const Rmse rf = rmse_vs_truth(fast, f.frames);
    Take cv = fast.measured;
    filter_take(cv, KalmanOptions{}, true);
    const Rmse rcv = rmse_vs_truth(fast, cv.frames);
    CleanOptions co;
    co.fill.method = FillMethod::None;
    const Rmse rc = rmse_vs_truth(fast, clean(fast.measured, co).take.frames);
    std::cout << "[ measure  ] RTS slow motion q=200: raw RMSE " << r.raw << " mm, smoothed " << r.est << " mm ("
              << 100 * (1 - r.est / r.raw) << " % lower); speech rate, CA q=3e5: " << rf.est << " mm ("
              << 100 * (1 - rf.est / rf.raw) << " % lower), CV q=2000: " << rcv.est << " mm ("
              << 100 * (1 - rcv.est / rcv.raw) << " % lower), clean() defaults: " << rc.est << " mm ("
              << 100 * (1 - rc.est / rc.raw) << " % lower)\n";
    EXPECT_LT(r.est, 0.3 * r.raw);
    EXPECT_LT(rf.est, 0.3 * rf.raw);
    EXPECT_LT(rc.est, 0.3 * rc.raw);
    EXPECT_LT(rf.est, rcv.est);
}

// Every spike (5–20 mm ghost / swap) is rejected by the gate; few real samples are.
TEST(CleanFilter, GateRejectsSpikes) {
    GroundTruthOptions go;
    go.spike_probability = 0.01;
    go.seed = 99;
    const GroundTruth g = make_ground_truth(go);
    FilterBank bank;
    const auto est = run_online(g, KalmanOptions{}, &bank);
    long spikes = 0, caught = 0, good = 0, false_rej = 0;
    for (size_t t = 1; t < est.size(); ++t)
        for (int i = 0; i < g.measured.marker_count(); ++i) {
            if (g.measured.frames[t].state[static_cast<size_t>(i)] != SampleState::Measured) continue;
            const bool rej = est[t].state[static_cast<size_t>(i)] == SampleState::Rejected;
            if (g.spike[t][static_cast<size_t>(i)]) {
                ++spikes;
                caught += rej;
            } else {
                ++good;
                false_rej += rej;
            }
        }
    std::cout << "[ measure  ] online gate: " << caught << " / " << spikes << " spikes rejected, " << false_rej
              << " / " << good << " good samples rejected\n";
    ASSERT_GT(spikes, 100);
    EXPECT_GE(static_cast<double>(caught) / spikes, 0.99);
    EXPECT_LT(static_cast<double>(false_rej) / good, 0.002);
    EXPECT_EQ(bank.counts().rejected, caught + false_rej);

    Take off = g.measured;
    const OfflineFilterStats st = filter_take(off, KalmanOptions{}, true);
    long off_caught = 0, total = 0;
    for (size_t t = 1; t < off.frames.size(); ++t)
        for (int i = 0; i < off.marker_count(); ++i)
            if (g.spike[t][static_cast<size_t>(i)]) off_caught += off.frames[t].state[static_cast<size_t>(i)] == SampleState::Rejected;
    for (auto c : st.rejected) total += c;
    std::cout << "[ measure  ] offline gate: " << off_caught << " / " << spikes << " spikes rejected\n";
    EXPECT_GE(static_cast<double>(off_caught) / spikes, 0.99);
    EXPECT_GE(total, off_caught);
}

// Fast lip strokes (10 mm in 80–150 ms, 2 000–7 700 mm/s² peak, with 0.2 mm camera noise)
// accelerate far beyond the motion model's process noise: a fixed gate rejects good samples
// there, the adaptive gate follows the motion it sees building up and rejects none, and a
// 2.5 mm jump off a track that fits (12 sigmas) is still rejected.
TEST(CleanFilter, AdaptiveGateFollowsFastStrokesAndStillRejectsJumps) {
    struct Run {
        int rejected = 0;
        bool spike_rejected = false;
    };
    auto run = [](double adapt, double stroke_s) {
        KalmanOptions o;
        o.measurement_sigma_mm = 0.2;
        o.gate_adapt = adapt;
        MarkerKalman k(o);
        std::mt19937_64 rng(3);
        std::normal_distribution<double> noise(0, 0.2);
        Run r;
        for (int t = 0; t < 450; ++t) {
            // A stroke at the start of every second, alternately up to 10 mm and back to 0.
            const double s = t * 0.01, phase = std::fmod(s, 1.0);
            const bool up = static_cast<int>(s) % 2 == 0;
            const double w = phase < stroke_s ? (1 - std::cos(M_PI * phase / stroke_s)) / 2 : 1.0;
            Eigen::Vector3d z(10 * (up ? w : 1 - w) + noise(rng), noise(rng), noise(rng));
            if (t == 440) z.x() += 2.5;  // at rest for 25 frames
            const FilteredSample f = k.update(&z, 0.01);
            const bool refused = f.result == StepResult::Rejected || f.result == StepResult::Reacquired;
            if (t == 440) r.spike_rejected = refused;
            else r.rejected += refused;
        }
        return r;
    };
    int fixed_rejected = 0;
    for (double stroke_s : {0.15, 0.12, 0.1, 0.08}) {
        const Run adaptive = run(0.5, stroke_s), fixed = run(0.0, stroke_s);
        EXPECT_EQ(adaptive.rejected, 0) << stroke_s;
        EXPECT_TRUE(adaptive.spike_rejected) << stroke_s;
        EXPECT_TRUE(fixed.spike_rejected) << stroke_s;
        fixed_rejected += fixed.rejected;
    }
    EXPECT_GT(fixed_rejected, 10) << "the strokes must be fast enough to trouble a fixed gate";
}

// A short gap is bridged by prediction (flagged Predicted, close to the truth), a long one
// gives up after max_predict_frames (Occluded), and the track restarts afterwards.
TEST(CleanFilter, PredictsThroughShortGapsAndGivesUp) {
    GroundTruthOptions go;
    go.gaps_per_marker = 0;
    go.spike_probability = 0;
    GroundTruth g = make_ground_truth(go);
    const int m = g.face[0];
    for (int t = 300; t < 305; ++t) g.measured.frames[static_cast<size_t>(t)].state[static_cast<size_t>(m)] = SampleState::Occluded;
    for (int t = 500; t < 540; ++t) g.measured.frames[static_cast<size_t>(t)].state[static_cast<size_t>(m)] = SampleState::Occluded;
    KalmanOptions o;
    o.max_predict_frames = 10;
    const auto est = run_online(g, o);
    for (int t = 300; t < 305; ++t) {
        EXPECT_EQ(est[static_cast<size_t>(t)].state[static_cast<size_t>(m)], SampleState::Predicted) << t;
        EXPECT_LT((est[static_cast<size_t>(t)].P.row(m) - g.truth.frames[static_cast<size_t>(t)].P.row(m)).norm(), 3.0) << t;
    }
    for (int t = 500; t < 510; ++t) EXPECT_EQ(est[static_cast<size_t>(t)].state[static_cast<size_t>(m)], SampleState::Predicted) << t;
    for (int t = 510; t < 540; ++t) EXPECT_EQ(est[static_cast<size_t>(t)].state[static_cast<size_t>(m)], SampleState::Occluded) << t;
    EXPECT_EQ(est[540].state[static_cast<size_t>(m)], SampleState::Measured);
    EXPECT_LT((est[545].P.row(m) - g.truth.frames[545].P.row(m)).norm(), 1.5);
}

// A real jump (the marker moved for good) is re-acquired after a few rejections.
TEST(CleanFilter, ReacquiresAfterPersistentJump) {
    KalmanOptions o;
    o.reacquire_after = 4;
    MarkerKalman k(o);
    Eigen::Vector3d z(10, 20, 30);
    for (int t = 0; t < 50; ++t) k.update(&z, 0.01);
    Eigen::Vector3d moved(40, 20, 30);
    StepResult last = StepResult::Updated;
    int rejected = 0;
    for (int t = 0; t < 10; ++t) {
        const FilteredSample s = k.update(&moved, 0.01);
        if (s.result == StepResult::Rejected) ++rejected;
        last = s.result;
        if (s.result == StepResult::Reacquired) break;
    }
    EXPECT_EQ(rejected, 3);
    EXPECT_EQ(last, StepResult::Reacquired);
    const FilteredSample s = k.update(&moved, 0.01);
    EXPECT_EQ(s.state, SampleState::Measured);
    EXPECT_LT((s.p - moved).norm(), 0.5);
}

// NaN coordinates are treated as occlusion, never propagated.
TEST(CleanFilter, NanMeasurementIsOcclusion) {
    MarkerKalman k;
    Eigen::Vector3d z(1, 2, 3);
    for (int t = 0; t < 5; ++t) k.update(&z, 0.01);
    Eigen::Vector3d bad(std::nan(""), 0, 0);
    const FilteredSample s = k.update(&bad, 0.01);
    EXPECT_EQ(s.state, SampleState::Predicted);
    EXPECT_TRUE(s.p.allFinite());
}

// Filled input samples are filtered like measurements but stay marked as filled.
TEST(CleanFilter, FilledInputStaysFilled) {
    KalmanOptions o;
    FilterBank bank(2, o);
    MarkerFrame in(2), out(2);
    int filled_out = 0, measured_out = 0;
    for (int t = 0; t < 40; ++t) {
        in.set(0, Eigen::Vector3d(1 + 0.01 * t, 2, 3));
        in.set(1, Eigen::Vector3d(4, 5 + 0.01 * t, 6), t >= 20 && t < 30 ? SampleState::Filled : SampleState::Measured);
        bank.update(in, 0.01, &out, nullptr);
        EXPECT_EQ(out.state[0], SampleState::Measured) << t;
        if (t >= 20 && t < 30) {
            EXPECT_EQ(out.state[1], SampleState::Filled) << t;
            filled_out += out.state[1] == SampleState::Filled;
        } else {
            measured_out += out.state[1] == SampleState::Measured;
        }
        EXPECT_NEAR(out.P(1, 1), 5 + 0.01 * t, 0.05) << t;
    }
    EXPECT_EQ(filled_out, 10);
    EXPECT_EQ(measured_out, 30);
}

}  // namespace
}  // namespace mofrag::clean
