// Sinks: the C3D recorder, the PC2 writer, the published view state and the statistics, each
// checked against what went in.
#include <gtest/gtest.h>

#include <algorithm>
#include <random>

#include "core/error.h"
#include "live/engine.h"
#include "live/faces.h"
#include "live/offline.h"
#include "live/sinks.h"
#include "live/sources.h"
#include "live/stats.h"
#include "replay/pc2.h"
#include "replay/take_io.h"
#include "tests/live/fixture.h"
#include "tests/support/test_support.h"

using namespace mofrag;
using test::face;
using test::rig;
namespace fs = std::filesystem;

TEST(LiveStats, HistogramQuantilesMatchTheSortedSamples) {
    std::mt19937 rng(3);
    std::lognormal_distribution<double> d(std::log(0.002), 0.6);  // ~2 ms
    live::LatencyHistogram h;
    std::vector<double> v;
    for (int k = 0; k < 20000; ++k) {
        const double x = d(rng);
        v.push_back(x);
        h.add(x);
    }
    std::sort(v.begin(), v.end());
    for (double q : {0.5, 0.9, 0.99}) {
        const double truth = 1e3 * v[static_cast<size_t>(std::ceil(q * v.size())) - 1];
        EXPECT_NEAR(h.quantile_ms(q), truth, 0.001) << q;  // within one 1 µs bin
    }
    EXPECT_NEAR(h.max_ms(), 1e3 * v.back(), 1e-9);
    h.add(0.5);  // beyond the bins: the maximum is exact
    EXPECT_NEAR(h.max_ms(), 500, 1e-9);
    EXPECT_NEAR(h.quantile_ms(1.0), 500, 1e-9);
}

TEST(LiveStats, CountsDroppedFramesOcclusionAndFaceFrames) {
    const test::RigTake rt = test::rig_take(rig(), 120);
    Take t = rt.take;
    t.frames.erase(t.frames.begin() + 50, t.frames.begin() + 55);  // 5 frame numbers never arrive
    ManualClock clock;
    live::Engine engine(t.layout, t.rate_hz, {}, nullptr, &clock);
    live::StatsSink stats;
    engine.add_sink(&stats);
    live::Pacing p;
    p.clock = &clock;
    live::TakeSource source(t, p);
    engine.run(source);
    const live::RunReport r = stats.report();
    EXPECT_EQ(r.frames, 115);
    EXPECT_EQ(r.dropped, 5);
    EXPECT_EQ(r.out_of_order, 0);
    EXPECT_EQ(r.face_frames, 0);
    EXPECT_NEAR(r.occluded_pct[5], 100.0 * 15 / 115, 1e-9);  // hidden in frames 40–59, of which 50–54 are gone
    EXPECT_NEAR(r.occluded_pct[0], 0, 1e-12);
    EXPECT_NEAR(r.source_rate_hz, 114.0 / (119.0 / 120.0), 1e-6);
}

TEST(LiveSinks, RecorderWritesTheRawFramesWhileSwitchedOn) {
    const fs::path dir = test::temp_dir("live_record");
    const test::RigTake rt = test::rig_take(rig(), 100);
    ManualClock clock;
    live::Engine engine(rt.take.layout, rt.take.rate_hz, {}, nullptr, &clock);
    live::RecordSink rec(dir, dir / "take.c3d");
    engine.add_sink(&rec);
    rec.begin(engine);
    for (int k = 0; k < 100; ++k) {
        if (k == 20) rec.request(true);
        if (k == 70) rec.request(false);
        engine.process(rt.take.frames[static_cast<size_t>(k)]);
    }
    EXPECT_FALSE(rec.recording());
    EXPECT_EQ(rec.frames(), 50);
    const Take back = replay::read_take(dir / "take.c3d");
    ASSERT_EQ(back.frame_count(), 50);
    EXPECT_EQ(back.layout.names(), rt.take.layout.names());
    EXPECT_EQ(back.first_frame, 21);
    for (int k = 0; k < 50; ++k)
        for (int i = 0; i < back.layout.size(); ++i) {
            const MarkerFrame& src = rt.take.frames[static_cast<size_t>(20 + k)];
            ASSERT_EQ(back.frames[static_cast<size_t>(k)].valid(i), src.valid(i)) << k << " " << i;
            if (src.valid(i)) {
                EXPECT_LT((back.frames[static_cast<size_t>(k)].P.row(i) - src.P.row(i)).norm(), 1e-3);
            }
        }
    EXPECT_TRUE(rec.error().empty());
}

// The hooks a companion recording (the reference video) follows: told the file at the first
// frame of each recording, and when it closed its first frame number, length, rate and the
// clock time of its first frame: the least-delayed frame of its first second (frames 1/120 s
// apart, received 4 ms late, one of them only 1 ms late, one 1 ms late after the first second).
TEST(LiveSinks, RecorderTellsItsHooksWhereEachRecordingStartsAndEnds) {
    const fs::path dir = test::temp_dir("live_record_hooks");
    test::RigTake rt = test::rig_take(rig(), 400, 120);
    for (std::size_t k = 0; k < rt.take.frames.size(); ++k) {
        const double late = k == 60 ? 0.001 : k == 200 ? 0.001 : 0.004;
        rt.take.frames[k].receive_time_s = 5.0 + static_cast<double>(k) / 120 + late;
    }
    ManualClock clock;
    live::Engine engine(rt.take.layout, rt.take.rate_hz, {}, nullptr, &clock);
    std::vector<std::string> events;
    std::vector<live::RecordedTake> stopped;
    live::RecordHooks hooks;
    hooks.started = [&](const fs::path& p) { events.push_back("started " + p.filename().string()); };
    hooks.stopped = [&](const live::RecordedTake& t) {
        events.push_back("stopped " + t.path.filename().string());
        stopped.push_back(t);
    };
    live::RecordSink rec(dir, dir / "take.c3d", false, hooks);
    engine.add_sink(&rec);
    rec.begin(engine);
    for (int k = 0; k < 400; ++k) {
        if (k == 20 || k == 320) rec.request(true);
        if (k == 300) rec.request(false);
        if (k == 21) {
            EXPECT_EQ(events.size(), 1u);  // at the recording's first frame
        }
        engine.process(rt.take.frames[static_cast<size_t>(k)]);
    }
    rec.end();
    ASSERT_EQ(events, (std::vector<std::string>{"started take.c3d", "stopped take.c3d", "started take.c3d", "stopped take.c3d"}));
    ASSERT_EQ(stopped.size(), 2u);
    EXPECT_EQ(stopped[0].first_frame, rt.take.frames[20].index);
    EXPECT_EQ(stopped[0].frames, 280);
    EXPECT_EQ(stopped[0].rate_hz, 120);
    EXPECT_NEAR(stopped[0].first_frame_time_s, 5.0 + 20.0 / 120 + 0.001, 1e-9);  // frame 60's delay
    EXPECT_TRUE(stopped[0].error.empty());
    EXPECT_EQ(stopped[1].first_frame, rt.take.frames[320].index);
    EXPECT_EQ(stopped[1].frames, 80);
    EXPECT_NEAR(stopped[1].first_frame_time_s, 5.0 + 320.0 / 120 + 0.004, 1e-9);
    // A hook that throws stops nothing: the recording is written, and says why.
    live::RecordHooks bad;
    bad.started = [](const fs::path&) { throw IoError("cam.mp4", "cannot write the video"); };
    live::RecordSink rec2(dir, dir / "take2.c3d", false, bad);
    live::Engine engine2(rt.take.layout, rt.take.rate_hz, {}, nullptr, &clock);
    engine2.add_sink(&rec2);
    rec2.begin(engine2);
    rec2.request(true);
    for (int k = 0; k < 30; ++k) engine2.process(rt.take.frames[static_cast<size_t>(k)]);
    rec2.end();
    EXPECT_EQ(rec2.frames(), 30);
    EXPECT_NE(rec2.error().find("cam.mp4: cannot write the video"), std::string::npos) << rec2.error();
    EXPECT_EQ(replay::read_take(dir / "take2.c3d").frame_count(), 30);
}

TEST(LiveSinks, PointCacheHoldsTheDeformedFaceOfEveryFrame) {
    const fs::path dir = test::temp_dir("live_pc2");
    // Clean head-space markers of known expressions: the mesh at each frame is the deformer's
    // answer for those markers, and the neutral frame gives back the neutral mesh.
    test::RigTake rt = test::rig_take(rig(), 12, 120, false);
    for (size_t k = 0; k < rt.take.frames.size(); ++k) {
        Positions P;
        sim::marker_positions(rig(), k == 0 ? Eigen::VectorXd::Zero(rig().shape_count()) : rt.weights[k], P);
        rt.take.frames[k].P = P;  // head space
    }
    // Unfolding off: the point cache is then the deformer's answer exactly (unfolding has its
    // own tests, test_face_unfold.cpp).
    live::EngineOptions eo = live::clean_input_options();
    eo.deform.unfold = false;
    const live::RunReport r = live::write_face_pc2(rt.take, face(), dir / "face.pc2", eo);
    EXPECT_EQ(r.frames, 12);
    replay::Pc2Header h;
    const auto frames = replay::read_pc2(dir / "face.pc2", &h);
    ASSERT_EQ(frames.size(), 12u);
    EXPECT_EQ(h.points, rig().neutral.vertex_count());
    EXPECT_LT((frames[0] - rig().neutral.V).cwiseAbs().maxCoeff(), 1e-3);  // float32 storage
    auto d = deform::make_deformer(deform::Method::Bids, *face(), {});
    Eigen::MatrixX3d V(rig().neutral.vertex_count(), 3);
    Positions P(face()->face.size(), 3);
    const auto rows = name_mapping(rt.take.layout, face()->face);
    std::vector<SampleState> st(static_cast<size_t>(P.rows()), SampleState::Measured);
    for (size_t k = 0; k < 12; ++k) {
        for (Eigen::Index i = 0; i < P.rows(); ++i) P.row(i) = rt.take.frames[k].P.row(rows[static_cast<size_t>(i)]);
        d->deform(P, st, V);
        EXPECT_LT((frames[k] - V).cwiseAbs().maxCoeff(), 1e-3) << k;
    }
    EXPECT_THROW(live::write_face_pc2(rt.take, nullptr, dir / "x.pc2"), UsageError);
}

TEST(LiveSinks, ViewSinkPublishesAtItsRateWithTheMeshInMeshSpace) {
    const test::RigTake rt = test::rig_take(rig(), 240, 120, true);
    ManualClock clock;
    live::EngineOptions o;
    o.face_every_frame = false;
    live::Engine engine(rt.take.layout, rt.take.rate_hz, o, face(), &clock);
    std::vector<std::shared_ptr<const ViewState>> got;
    live::ViewSink view([&](std::shared_ptr<const ViewState> s) { got.push_back(std::move(s)); }, 30);
    live::StatsSink stats;
    engine.add_sink(&stats);
    engine.add_sink(&view);
    stats.begin(engine);
    view.begin(engine);
    for (int k = 0; k < 240; ++k) {
        clock.set(k / 120.0);
        engine.process(rt.take.frames[static_cast<size_t>(k)]);
    }
    // 2 s at 30 states per second (the first frame is always published).
    EXPECT_NEAR(static_cast<double>(got.size()), 60, 1);
    EXPECT_EQ(stats.report().face_frames, static_cast<std::int64_t>(got.size()));  // deformed only when shown
    const ViewState& s = *got.back();
    ASSERT_TRUE(s.mesh && s.V && s.mesh_pose);
    // Posed into capture space, the mesh lies where the markers are: the nose-tip-ish vertex of
    // a marker bound to the mesh sits on that marker.
    const int row = 0;
    const int v = *rig().layout[row].vertex;
    const Eigen::Vector3d placed = *s.mesh_pose * Eigen::Vector3d(s.V->row(v).cast<double>().transpose());
    EXPECT_LT((placed - Eigen::Vector3d(s.markers.row(row).transpose())).norm(), 1.0);
    EXPECT_GT(s.markers.row(row).norm(), 1000);  // markers are shown in capture space
    EXPECT_LT(s.V->row(v).norm(), 500);         // the mesh stays in mesh space
}

// A take whose gap was filled and written to C3D shows the fill in the monitor after the
// round trip: the published state says "filled" where the file holds an estimate.
TEST(LiveSinks, FilledSamplesOfAWrittenTakeAreShownAsFilled) {
    test::RigTake rt = test::rig_take(rig(), 120, 120, false);
    for (int k = 40; k < 60; ++k) rt.take.frames[static_cast<size_t>(k)].state[5] = SampleState::Filled;
    const fs::path p = test::temp_dir("filledview") / "filled.c3d";
    replay::write_take(p, rt.take);
    const Take back = replay::read_take(p);
    live::EngineOptions o;
    live::Engine engine(back.layout, back.rate_hz, o, face(), nullptr);
    std::vector<std::shared_ptr<const ViewState>> got;
    live::ViewSink view([&](std::shared_ptr<const ViewState> s) { got.push_back(std::move(s)); }, -1);
    engine.add_sink(&view);
    view.begin(engine);
    int filled_shown = 0, other_filled = 0;
    for (int k = 0; k < 120; ++k) {
        view.force_next();
        engine.process(back.frames[static_cast<size_t>(k)]);
        ASSERT_FALSE(got.empty());
        const ViewState& s = *got.back();
        for (int i = 0; i < static_cast<int>(s.state.size()); ++i) {
            const bool f = s.state[static_cast<size_t>(i)] == SampleState::Filled;
            if (i == 5 && k >= 40 && k < 60) filled_shown += f;
            else other_filled += f;
        }
    }
    EXPECT_EQ(filled_shown, 20);
    EXPECT_EQ(other_filled, 0);
}
