// Rigid head-motion removal and the online pipeline against generated ground truth.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <iostream>
#include <random>

#include "clean/clean.h"
#include "clean/kalman_filter.h"
#include "clean/pipeline.h"
#include "clean/rigid_removal.h"
#include "core/error.h"
#include "tests/clean/ground_truth.h"

namespace mofrag::clean {
namespace {

using test::GroundTruth;
using test::GroundTruthOptions;
using test::make_ground_truth;

// Head-frame truth: the head's local positions seen from the pose of reference frame r.
Eigen::Vector3d truth_head(const GroundTruth& g, int t, int i, int r) {
    return g.pose[static_cast<size_t>(r)] * Eigen::Vector3d(g.local.frames[static_cast<size_t>(t)].P.row(i).transpose());
}

double head_rms(const GroundTruth& g, const Take& stabilized, int ref, const std::vector<int>& rows) {
    double ss = 0;
    long n = 0;
    for (size_t t = 0; t < stabilized.frames.size(); ++t)
        for (int i : rows) {
            const auto& f = stabilized.frames[t];
            if (!f.valid(i)) continue;
            ss += (Eigen::Vector3d(f.P.row(i).transpose()) - truth_head(g, static_cast<int>(t), i, ref)).squaredNorm();
            ++n;
        }
    return std::sqrt(ss / std::max(1L, n));
}

// RMS distance between estimated and true head-frame points after removing the one constant
// rigid transform between the two head frames (a head frame defined by a noisy reference
// frame differs from the true one by a fixed offset that is not a stabilisation error).
double aligned_rms(const std::vector<Eigen::Vector3d>& est, const std::vector<Eigen::Vector3d>& tru) {
    Eigen::Matrix3Xd a(3, est.size()), b(3, tru.size());
    for (size_t i = 0; i < est.size(); ++i) {
        a.col(static_cast<Eigen::Index>(i)) = est[i];
        b.col(static_cast<Eigen::Index>(i)) = tru[i];
    }
    Eigen::Isometry3d T;
    T.matrix() = Eigen::umeyama(a, b, false);
    return std::sqrt(((T * a) - b).colwise().squaredNorm().mean());
}

TEST(CleanRigid, WeightedFitMatchesUmeyama) {
    std::mt19937 rng(5);
    std::normal_distribution<double> n(0, 1);
    Eigen::Matrix3Xd a(3, 7);
    for (int i = 0; i < 7; ++i) a.col(i) = 50 * Eigen::Vector3d(n(rng), n(rng), n(rng));
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
    T.translation() = Eigen::Vector3d(10, -20, 300);
    Eigen::Matrix3Xd b = T * a;
    for (int i = 0; i < 7; ++i) b.col(i) += 0.5 * Eigen::Vector3d(n(rng), n(rng), n(rng));
    Eigen::Isometry3d F;
    ASSERT_TRUE(weighted_rigid_fit(a, b, nullptr, &F));
    const Eigen::Matrix4d U = Eigen::umeyama(a, b, false);
    EXPECT_LT((F.matrix() - U).cwiseAbs().maxCoeff(), 1e-9);
    // Zero weight = left out.
    std::vector<double> w(7, 1.0);
    w[3] = 0;
    b.col(3) += Eigen::Vector3d(100, 0, 0);
    Eigen::Matrix3Xd a6(3, 6), b6(3, 6);
    for (int i = 0, k = 0; i < 7; ++i)
        if (i != 3) {
            a6.col(k) = a.col(i);
            b6.col(k++) = b.col(i);
        }
    ASSERT_TRUE(weighted_rigid_fit(a, b, w.data(), &F));
    EXPECT_LT((F.matrix() - Eigen::umeyama(a6, b6, false)).cwiseAbs().maxCoeff(), 1e-9);
    // Collinear points have no unique rotation.
    Eigen::Matrix3Xd line(3, 4);
    for (int i = 0; i < 4; ++i) line.col(i) = Eigen::Vector3d(i, 2 * i, 3 * i);
    EXPECT_FALSE(weighted_rigid_fit(line, line, nullptr, &F));
}

// Noise-free jig: the online stabiliser recovers head-frame positions exactly (≪ 0.1 mm).
TEST(CleanRigid, NoiseFreeJigRecoversHeadFrame) {
    GroundTruthOptions go;
    go.noise_mm = 0;
    go.spike_probability = 0;
    const GroundTruth g = make_ground_truth(go);
    RigidOptions ro;
    ro.jig = g.jig;
    ro.stable = g.stable;
    RigidStabilizer s(g.measured.marker_count(), ro);
    Take out = g.measured;
    for (size_t t = 0; t < out.frames.size(); ++t) {
        const RigidResult r = s.update(g.measured.frames[t], &out.frames[t]);
        ASSERT_EQ(r.status, PoseStatus::Jig) << t;
        EXPECT_LT(r.rms_mm, 1e-6);
    }
    std::vector<int> all(static_cast<size_t>(g.measured.marker_count()));
    for (size_t i = 0; i < all.size(); ++i) all[i] = static_cast<int>(i);
    const double rms = head_rms(g, out, 0, all);
    std::cout << "[ measure  ] noise-free jig: head-frame RMS error " << rms << " mm\n";
    EXPECT_LT(rms, 1e-6);
}

// 0.3 mm noise on every marker (jig included): RTS smoothing + offline stabilisation
// (averaged reference shape, Huber refinement on the forehead markers) recovers head-frame
// positions within 0.1 mm RMS of truth.
TEST(CleanRigid, NoisyTakeAfterRtsRecoversHeadFrame) {
    GroundTruthOptions go = test::without_spikes_or_gaps();
    const GroundTruth g = make_ground_truth(go);
    Take t = g.measured;
    // The cleaner's smoother (constant acceleration); markers fixed on the head move with the
    // head only (≤ 0.5 Hz): lower jerk noise for them, as clean() does.
    std::vector<int> rigid = g.jig;
    rigid.insert(rigid.end(), g.stable.begin(), g.stable.end());
    KalmanOptions head = rts_kalman_defaults();
    head.process_noise = 2.0e3;
    filter_take(t, head, true, rigid);
    filter_take(t, rts_kalman_defaults(), true, g.face);
    RigidOptions ro;
    ro.jig = g.jig;
    ro.stable = g.stable;
    const StabilizeReport rep = stabilize_take(t, ro);
    ASSERT_EQ(rep.jig_frames, static_cast<std::int64_t>(t.frames.size()));
    // Pose error alone: the true local marker positions carried into head space by the
    // estimated pose, against the truth; and the stabilised rigid markers themselves.
    std::vector<Eigen::Vector3d> pe, pt, me, mt;
    for (size_t k = 0; k < t.frames.size(); ++k) {
        const Eigen::Isometry3d est_local_to_head = rep.frames[k].pose.inverse(Eigen::Isometry) * g.pose[k];
        for (int i = 0; i < t.marker_count(); ++i) {
            const Eigen::Vector3d L = g.local.frames[k].P.row(i).transpose();
            pe.push_back(est_local_to_head * L);
            pt.push_back(g.pose[static_cast<size_t>(rep.reference_frame)] * L);
        }
        for (int i : rigid) {
            me.push_back(t.frames[k].P.row(i).transpose());
            mt.push_back(truth_head(g, static_cast<int>(k), i, rep.reference_frame));
        }
    }
    const double pose_rms = aligned_rms(pe, pt);
    const double marker_rms = aligned_rms(me, mt);
    std::cout << "[ measure  ] 0.3 mm noise on all markers, RTS + stabilise: pose-induced head-frame error " << pose_rms
              << " mm RMS (all 40 markers), stabilised jig + forehead markers vs truth " << marker_rms << " mm RMS\n";
    EXPECT_LT(pose_rms, 0.1);
    EXPECT_LT(marker_rms, 0.1);
}

// Fewer than 3 jig markers: degraded (stable markers carry the pose) or held, never a crash.
TEST(CleanRigid, DegradesGracefullyWithoutJig) {
    GroundTruthOptions go;
    go.noise_mm = 0;
    go.spike_probability = 0;
    go.gaps_per_marker = 0;
    GroundTruth g = make_ground_truth(go);
    RigidOptions ro;
    ro.jig = g.jig;
    ro.stable = g.stable;
    RigidStabilizer s(g.measured.marker_count(), ro);
    MarkerFrame out(g.measured.marker_count());
    s.update(g.measured.frames[0], &out);
    MarkerFrame f = g.measured.frames[10];
    for (size_t k = 2; k < g.jig.size(); ++k) f.state[static_cast<size_t>(g.jig[k])] = SampleState::Occluded;
    RigidResult r = s.update(f, &out);
    EXPECT_EQ(r.status, PoseStatus::Degraded);
    EXPECT_EQ(r.jig_used, 2);
    EXPECT_LT((r.pose.matrix() - g.pose[10].matrix() * g.pose[0].inverse().matrix()).cwiseAbs().maxCoeff(), 1e-6);
    for (int i : g.stable) f.state[static_cast<size_t>(i)] = SampleState::Occluded;
    for (int i : g.jig) f.state[static_cast<size_t>(i)] = SampleState::Occluded;
    r = s.update(f, &out);
    EXPECT_EQ(r.status, PoseStatus::Held);
    EXPECT_TRUE(out.P.allFinite());
    // No reference ever: None, output = input.
    RigidStabilizer fresh(g.measured.marker_count(), ro);
    r = fresh.update(f, &out);
    EXPECT_EQ(r.status, PoseStatus::None);
    EXPECT_EQ(out.P, f.P);
}

TEST(CleanRigid, OfflineStabilizeThrowsWhenJigNeverVisible) {
    GroundTruthOptions go;
    go.frames = 50;
    GroundTruth g = make_ground_truth(go);
    for (auto& f : g.measured.frames)
        for (int i : g.jig) f.state[static_cast<size_t>(i)] = SampleState::Occluded;
    RigidOptions ro;
    ro.jig = g.jig;
    try {
        stabilize_take(g.measured, ro);
        FAIL() << "expected an error";
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("jig"), std::string::npos) << e.what();
    }
}

TEST(CleanRigid, FindsJigByNameAndByRigidity) {
    const GroundTruth g = make_ground_truth();
    EXPECT_EQ(jig_rows_by_name(g.measured.layout), g.jig);  // group jig
    Take t = g.truth;
    for (int i = 0; i < t.marker_count(); ++i) t.layout[i].group = MarkerGroup::Other;
    EXPECT_EQ(jig_rows_by_name(t.layout), g.jig);  // names root-*
    // Rigid set: jig + forehead markers are all rigid on the head; the face ones are not.
    const std::vector<int> rig = rigid_set_by_distance(g.measured, 1.0);
    std::vector<int> expect = g.jig;
    expect.insert(expect.end(), g.stable.begin(), g.stable.end());
    EXPECT_EQ(rig, expect);
    const std::vector<int> still = least_moving_rows(g.measured, g.jig, 4);
    EXPECT_EQ(still, g.stable);
}

// Whole online chain: filtered head-space output is closer to the truth than raw data
// stabilised the same way, spikes are counted, sinks see every frame. The gate works in head
// space in units of each sample's own uncertainty (camera noise and the head pose's), so
// every spike clearly beyond it (≥ 6 mm here) is rejected; a spike of 5 mm on a marker far
// from the band may sit inside 6 sigmas.
TEST(CleanPipeline, OnlineChainFiltersAndStabilizes) {
    const GroundTruth g = make_ground_truth();
    PipelineOptions po;
    Pipeline p(g.measured.layout, po);
    EXPECT_EQ(p.jig_rows(), g.jig);
    EXPECT_EQ(p.stable_rows(), g.stable);
    PipelineOptions raw_o = po;
    raw_o.filter = false;
    Pipeline raw(g.measured.layout, raw_o);
    std::vector<Eigen::Vector3d> fe, re, tr;
    long spikes = 0, caught = 0, big = 0, big_caught = 0;
    for (size_t t = 0; t < g.measured.frames.size(); ++t) {
        const PipelineFrame& f = p.process(g.measured.frames[t]);
        const PipelineFrame& r = raw.process(g.measured.frames[t]);
        ASSERT_EQ(f.pose_status, PoseStatus::Jig) << t;
        EXPECT_EQ(f.sequence, static_cast<std::int64_t>(t));
        for (int i : g.face) {
            if (g.spike[t][static_cast<size_t>(i)]) {
                ++spikes;
                const bool rejected = f.filtered.state[static_cast<size_t>(i)] == SampleState::Rejected;
                caught += rejected;
                if ((g.measured.frames[t].P.row(i) - g.truth.frames[t].P.row(i)).norm() >= 6.0) {
                    ++big;
                    big_caught += rejected;
                }
                continue;
            }
            if (t < 10 || g.measured.frames[t].state[static_cast<size_t>(i)] != SampleState::Measured) continue;
            tr.push_back(truth_head(g, static_cast<int>(t), i, 0));
            fe.push_back(f.stabilized.P.row(i).transpose());
            re.push_back(r.stabilized.P.row(i).transpose());
        }
    }
    const double e = aligned_rms(fe, tr), rr = aligned_rms(re, tr);
    std::cout << "[ measure  ] pipeline head-space face RMSE: filtered " << e << " mm, raw " << rr << " mm; spikes "
              << caught << "/" << spikes << "\n";
    EXPECT_LT(e, 0.85 * rr);
    EXPECT_GT(big, spikes / 2);
    EXPECT_EQ(big_caught, big);
    EXPECT_GE(caught, spikes - 2);
    EXPECT_GE(p.filters().counts().rejected, caught);
}

// The fixed-lag output in head space: posed by its own fit on the smoothed markers, it is
// closer to the head-space truth than the zero-delay stabilised output of the same frames.
TEST(CleanPipeline, FixedLagStabilizedBeatsOnline) {
    GroundTruthOptions go = test::without_spikes_or_gaps();
    const GroundTruth g = make_ground_truth(go);
    PipelineOptions po;
    constexpr int lag = 8;
    po.kalman.fixed_lag_frames = lag;
    Pipeline p(g.measured.layout, po);
    std::vector<Eigen::Vector3d> online, lagged, tr_on, tr_lag;
    for (size_t t = 0; t < g.measured.frames.size(); ++t) {
        const PipelineFrame& f = p.process(g.measured.frames[t]);
        for (int i : g.face) {
            if (t >= 20) {
                tr_on.push_back(truth_head(g, static_cast<int>(t), i, 0));
                online.push_back(f.stabilized.P.row(i).transpose());
            }
            if (f.lagged_valid && t >= 20 + lag) {
                ASSERT_EQ(f.lagged_pose_status, PoseStatus::Jig) << t;
                ASSERT_EQ(f.lagged_stabilized.index, static_cast<std::int64_t>(t - lag));
                tr_lag.push_back(truth_head(g, static_cast<int>(t - lag), i, 0));
                lagged.push_back(f.lagged_stabilized.P.row(i).transpose());
            }
        }
    }
    ASSERT_GT(lagged.size(), 1000u);
    const double e_on = aligned_rms(online, tr_on), e_lag = aligned_rms(lagged, tr_lag);
    std::cout << "[ measure  ] head-space face RMSE: online " << e_on << " mm, fixed lag " << lag << ": " << e_lag << " mm\n";
    EXPECT_LT(e_lag, 0.8 * e_on);
}

// A layout that names no forehead / nose markers and a band of 3: after auto_stable_frames
// the pipeline picks the markers that do not move on the head (the generated forehead rows)
// by their head-space spread, and head space stays where it was.
TEST(CleanPipeline, ChoosesStableMarkersOnline) {
    GroundTruthOptions go = test::without_spikes_or_gaps();
    go.noisy_jig = false;
    go.jig_markers = 3;
    const GroundTruth g = make_ground_truth(go);
    std::vector<MarkerInfo> infos;
    for (int i = 0; i < g.measured.layout.size(); ++i) {
        MarkerInfo m = g.measured.layout[i];
        if (m.group == MarkerGroup::Forehead) {
            m.group = MarkerGroup::Cheek;
            m.name = "spot" + std::to_string(i);  // no group from the name either
        }
        infos.push_back(m);
    }
    PipelineOptions po;
    po.filter = false;  // exact jig and stable markers stay exact
    po.auto_stable_frames = 50;
    Pipeline p(MarkerLayout(infos), po);
    EXPECT_TRUE(p.stable_rows().empty());
    double before = 0, after = 0;
    for (size_t t = 0; t < g.measured.frames.size(); ++t) {
        const PipelineFrame& f = p.process(g.measured.frames[t]);
        if (t == 48) {
            EXPECT_TRUE(p.stable_rows().empty());
        }
        if (t == 49) {  // the 50th posed frame completes the statistics
            std::vector<int> chosen = p.stable_rows();
            std::sort(chosen.begin(), chosen.end());
            EXPECT_EQ(chosen, g.stable);
        }
        // The jig is exact, so head space is the reference frame's, before and after the switch.
        for (int i : g.stable) {
            const double e = (Eigen::Vector3d(f.stabilized.P.row(i).transpose()) - truth_head(g, static_cast<int>(t), i, 0)).norm();
            (t < 50 ? before : after) = std::max(t < 50 ? before : after, e);
        }
    }
    std::cout << "[ measure  ] auto stable rows: max head-space error " << before << " mm before, " << after << " mm after\n";
    EXPECT_LT(after, 1e-6);
}

class VectorSource : public FrameSource {
public:
    explicit VectorSource(const Take& t) : t_(t) {}
    const MarkerLayout& layout() const override { return t_.layout; }
    double rate_hz() const override { return t_.rate_hz; }
    std::optional<MarkerFrame> next() override {
        if (i_ >= t_.frames.size()) return std::nullopt;
        return t_.frames[i_++];
    }
    bool finished() const override { return i_ >= t_.frames.size(); }

private:
    const Take& t_;
    size_t i_ = 0;
};

TEST(CleanPipeline, RunCallsSinksAndStops) {
    GroundTruthOptions go;
    go.frames = 200;
    const GroundTruth g = make_ground_truth(go);
    VectorSource src(g.measured);
    PipelineOptions po;
    po.kalman.fixed_lag_frames = 5;
    Pipeline p(g.measured.layout, po);
    std::int64_t seen = 0, lagged = 0;
    p.add_sink([&](const PipelineFrame& f) {
        ++seen;
        if (f.lagged_valid) {
            ++lagged;
            EXPECT_EQ(f.lagged.index, f.raw.index - 5);
        }
        if (seen == 150) p.stop();
    });
    const PipelineSummary s = p.run(src);
    EXPECT_EQ(s.frames, 150);
    EXPECT_EQ(seen, 150);
    EXPECT_EQ(lagged, 145);
    EXPECT_EQ(s.pose_jig, 150);
    EXPECT_GT(s.totals.measured, 0);
}

// A frame with more markers than the layout grows the chain; NaN input is occlusion.
TEST(CleanPipeline, GrowsAndScreensNan) {
    GroundTruthOptions go;
    go.frames = 30;
    const GroundTruth g = make_ground_truth(go);
    Pipeline p(g.measured.layout, PipelineOptions{});
    for (int t = 0; t < 20; ++t) p.process(g.measured.frames[static_cast<size_t>(t)]);
    MarkerFrame f = g.measured.frames[20];
    f.P(g.face[0], 1) = std::nan("");
    const PipelineFrame& out = p.process(f);
    EXPECT_NE(out.filtered.state[static_cast<size_t>(g.face[0])], SampleState::Measured);
    EXPECT_TRUE(out.stabilized.P.allFinite());
    MarkerFrame big(g.measured.marker_count() + 2);
    big.P.topRows(g.measured.marker_count()) = g.measured.frames[21].P;
    for (int i = 0; i < g.measured.marker_count(); ++i) big.state[static_cast<size_t>(i)] = g.measured.frames[21].state[static_cast<size_t>(i)];
    const PipelineFrame& o2 = p.process(big);
    EXPECT_EQ(o2.raw.size(), g.measured.marker_count() + 2);
    EXPECT_EQ(p.layout().size(), g.measured.marker_count() + 2);
}

}  // namespace
}  // namespace mofrag::clean
