// The engine: replay equivalence over three real paths (a take unpaced, a take paced on a
// manual clock, the take served by a Vicon server and received over loopback TCP), head
// space = mesh space, and markers-only / bad-input behaviour.
#include <gtest/gtest.h>

#include <chrono>
#include <iostream>
#include <thread>

#include "capture/vicon_client.h"
#include "capture/vicon_server.h"
#include "core/error.h"
#include "live/engine.h"
#include "live/faces.h"
#include "live/sources.h"
#include "tests/live/fixture.h"

using namespace mofrag;
using test::face;
using test::rig;

namespace {

// Everything the engine produced for one frame.
struct Output {
    std::int64_t index = 0;
    Positions filtered, stabilized;
    std::vector<SampleState> state;
    Eigen::MatrixX3d V;
};

class Collect final : public live::Sink {
public:
    void frame(const live::EngineFrame& f) noexcept override {
        Output o;
        o.index = f.pipeline->raw.index;
        o.filtered = f.pipeline->filtered.P;
        o.stabilized = f.pipeline->stabilized.P;
        o.state = f.pipeline->filtered.state;
        if (f.V) o.V = *f.V;
        out.push_back(std::move(o));
    }
    std::vector<Output> out;
};


// Largest difference between two runs over every frame: positions of rows with a position,
// and the mesh; states must match exactly.
double max_difference(const std::vector<Output>& a, const std::vector<Output>& b) {
    EXPECT_EQ(a.size(), b.size());
    double worst = 0;
    std::string where;
    auto note = [&](double d, size_t k, const char* what, Eigen::Index i) {
        if (d > worst) {
            worst = d;
            where = std::string(what) + " row " + std::to_string(i) + " of frame " + std::to_string(k);
        }
    };
    for (size_t k = 0; k < std::min(a.size(), b.size()); ++k) {
        EXPECT_EQ(a[k].index, b[k].index) << "frame " << k;
        EXPECT_EQ(a[k].state, b[k].state) << "frame " << k;
        for (Eigen::Index i = 0; i < a[k].filtered.rows(); ++i) {
            if (!has_position(a[k].state[static_cast<size_t>(i)])) continue;
            note((a[k].filtered.row(i) - b[k].filtered.row(i)).cwiseAbs().maxCoeff(), k, "filtered", i);
            note((a[k].stabilized.row(i) - b[k].stabilized.row(i)).cwiseAbs().maxCoeff(), k, "stabilized", i);
        }
        EXPECT_EQ(a[k].V.rows(), b[k].V.rows());
        if (a[k].V.rows() == b[k].V.rows() && a[k].V.rows() > 0) {
            Eigen::Index i = 0;
            const double d = (a[k].V - b[k].V).rowwise().norm().maxCoeff(&i);
            note(d, k, "mesh vertex", i);
        }
    }
    if (worst > 0) std::cout << "[ measured ] largest difference: " << worst << " mm, " << where << "\n";
    return worst;
}

std::vector<Output> run_unpaced(const Take& take) {
    ManualClock clock;
    live::Engine engine(take.layout, take.rate_hz, {}, face(), &clock);
    Collect c;
    engine.add_sink(&c);
    live::Pacing p;
    p.clock = &clock;
    live::TakeSource source(take, p);
    engine.run(source);
    return std::move(c.out);
}

}  // namespace

TEST(LiveEngine, ReplayEquivalenceTakeUnpacedPacedAndLoopbackFeed) {
    // The server streams from the moment it starts and loops, numbering its ticks on; the
    // client keeps the first whole pass after it connected (pass k numbers frames as the take
    // + k × its length), and the take is compared renumbered the same way.
    const test::RigTake rt = test::rig_take(rig(), 240);
    const std::int64_t N = rt.take.frame_count();
    std::vector<MarkerFrame> frames;
    MarkerLayout fed_layout;
    double fed_rate = 0;
    std::int64_t pass = -1;
    {
        capture::ServerOptions so;
        so.port = 0;
        so.loop = true;
        so.log = [](const std::string&) {};
        capture::ViconServer server(capture::take_script(rt.take, "face"), so);
        server.start();
        auto client = live::open_feed("127.0.0.1", server.port());
        ASSERT_TRUE(client->wait_ready(10));
        const auto t0 = std::chrono::steady_clock::now();
        while (static_cast<std::int64_t>(frames.size()) < N &&
               std::chrono::steady_clock::now() - t0 < std::chrono::seconds(60)) {
            auto f = client->next();
            if (!f) continue;
            const std::int64_t k = (f->index - rt.take.first_frame) / N;  // the pass it belongs to
            const bool first_of_pass = (f->index - rt.take.first_frame) % N == 0;
            if (pass >= 0 && f->index != rt.take.first_frame + pass * N + static_cast<std::int64_t>(frames.size())) {
                frames.clear();  // a frame was lost on the way: start again with the next pass
                pass = -1;
            }
            if (pass < 0) {
                if (!first_of_pass) continue;
                pass = k;
            }
            frames.push_back(std::move(*f));
        }
        fed_layout = client->layout();
        fed_rate = client->rate_hz();
        client->stop();
        server.stop();
    }
    ASSERT_EQ(static_cast<std::int64_t>(frames.size()), N);
    ASSERT_EQ(fed_layout.names(), rt.take.layout.names());
    Take take = rt.take;
    for (auto& f : take.frames) f.index += pass * N;
    take.first_frame += pass * N;

    // (a) The take unpaced.
    const std::vector<Output> unpaced = run_unpaced(take);
    ASSERT_EQ(unpaced.size(), take.frames.size());

    // (b) The same take paced on a manual clock: nothing comes before it is due.
    std::vector<Output> paced;
    {
        ManualClock clock;
        live::Engine engine(take.layout, take.rate_hz, {}, face(), &clock);
        Collect c;
        engine.add_sink(&c);
        live::Pacing p;
        p.paced = true;
        p.clock = &clock;
        p.origin_s = 0;
        p.sleep = false;
        live::TakeSource source(take, p);
        int not_due = 0;
        while (!source.finished()) {
            auto f = source.next();
            if (!f) {
                ++not_due;
                clock.advance(1.0 / (3 * take.rate_hz));
                continue;
            }
            // Frame k is handed out only once the clock has reached k / rate.
            EXPECT_GE(clock.now_s() + 1e-12, static_cast<double>(c.out.size()) / take.rate_hz);
            engine.process(*f);
        }
        EXPECT_GT(not_due, 200);
        paced = std::move(c.out);
    }

    // (c) Served by a real Vicon DataStream server, received by the feed client over TCP.
    std::vector<Output> fed;
    {
        ManualClock clock;
        live::Engine engine(fed_layout, fed_rate, {}, face(), &clock);
        Collect c;
        engine.add_sink(&c);
        for (const auto& f : frames) engine.process(f);
        fed = std::move(c.out);
    }
    const double d_paced = max_difference(unpaced, paced);
    const double d_feed = max_difference(unpaced, fed);
    std::cout << "[ measured ] " << unpaced.size() << " frames; max difference paced " << d_paced << " mm, feed "
              << d_feed << " mm\n";
    RecordProperty("max_difference_feed_mm", std::to_string(d_feed));
    EXPECT_EQ(d_paced, 0.0);
    EXPECT_EQ(d_feed, 0.0);
}

TEST(LiveEngine, HeadSpaceIsMeshSpace) {
    // No expression change would leave the mesh at rest; the head still moves a metre away.
    const test::RigTake rt = test::rig_take(rig(), 200);
    const std::vector<Output> out = run_unpaced(rt.take);
    const auto jig = rig().layout.indices_in(MarkerGroup::Jig);
    ASSERT_GE(jig.size(), 3u);
    double worst_jig = 0, worst_face = 0;
    for (size_t k = 100; k < out.size(); ++k) {  // after the filter has settled
        for (size_t j = 0; j < jig.size(); ++j)
            worst_jig = std::max(worst_jig, (out[k].stabilized.row(jig[j]) - rig().jig_rest.row(static_cast<Eigen::Index>(j))).norm());
        // Markers on the skin, in head space, are where the rig puts them for that pose.
        Positions truth;
        sim::marker_positions(rig(), rt.weights[k], truth);
        for (int i = 0; i < truth.rows(); ++i)
            if (has_position(out[k].state[static_cast<size_t>(i)]) && rig().layout[i].group != MarkerGroup::Jig)
                worst_face = std::max(worst_face, (out[k].stabilized.row(i) - truth.row(i)).norm());
    }
    std::cout << "[ measured ] head space vs mesh space: jig " << worst_jig << " mm, face markers " << worst_face << " mm\n";
    EXPECT_LT(worst_jig, 0.5);   // the Kalman filter's lag on a moving head, no offset
    EXPECT_LT(worst_face, 1.5);  // the filter lags a fast jaw a little
}

TEST(LiveEngine, AFaceTheSourceDoesNotDriveIsOneClearError) {
    Take t;
    t.layout = MarkerLayout::from_names({"A", "B", "C", "D"});
    t.rate_hz = 100;
    try {
        live::Engine engine(t.layout, t.rate_hz, {}, face());
        FAIL() << "expected UsageError";
    } catch (const UsageError& e) {
        EXPECT_NE(std::string(e.what()).find("shares only 0 marker names"), std::string::npos) << e.what();
    }
    std::string note;
    auto e = live::make_engine(t.layout, t.rate_hz, {}, face(), nullptr, &note);
    EXPECT_EQ(e->face(), nullptr);
    EXPECT_FALSE(note.empty());
}

TEST(LiveEngine, FramesOfAnotherSizeAreCutOrPaddedToTheLayout) {
    const test::RigTake rt = test::rig_take(rig(), 20, 120, false);
    ManualClock clock;
    live::Engine engine(rt.take.layout, rt.take.rate_hz, {}, nullptr, &clock);
    MarkerFrame small(3);
    small.index = 1;
    for (int i = 0; i < 3; ++i) small.set(i, rt.take.frames[0].P.row(i).transpose());
    const live::EngineFrame& f = engine.process(small);
    ASSERT_EQ(f.pipeline->raw.size(), rt.take.layout.size());
    EXPECT_TRUE(f.pipeline->raw.valid(2));
    EXPECT_FALSE(f.pipeline->raw.valid(3));
    MarkerFrame big(rt.take.layout.size() + 4);
    big.index = 2;
    const live::EngineFrame& g = engine.process(big);
    EXPECT_EQ(g.pipeline->raw.size(), rt.take.layout.size());
    EXPECT_EQ(f.V, nullptr);
    engine.process(rt.take.frames[2]);  // the layout's own size
    EXPECT_EQ(engine.resized_frames(), 2);
}
