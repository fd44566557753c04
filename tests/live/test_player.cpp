// The monitor's live path without a window: a take with play / pause / seek / step, and a
// loopback feed whose published face follows the markers.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <mutex>
#include <thread>

#include "capture/vicon_server.h"
#include "live/faces.h"
#include "live/loopback.h"
#include "live/player.h"
#include "replay/c3d.h"
#include "tests/live/fixture.h"
#include "tests/support/test_support.h"

using namespace mofrag;
using test::face;
using test::rig;
namespace fs = std::filesystem;

namespace {

// The newest published state, waited for until `pred` holds (or 10 s).
struct Latest {
    std::mutex m;
    std::shared_ptr<const ViewState> s;
    std::int64_t count = 0;
    void set(std::shared_ptr<const ViewState> v) {
        std::lock_guard lock(m);
        s = std::move(v);
        ++count;
    }
    template <class P>
    std::shared_ptr<const ViewState> wait(P pred) {
        for (int k = 0; k < 1000; ++k) {
            {
                std::lock_guard lock(m);
                if (s && pred(*s)) return s;
            }
            std::this_thread::sleep_for(std::chrono::milliseconds(10));
        }
        std::lock_guard lock(m);
        return nullptr;
    }
};
}  // namespace

TEST(LivePlayer, TakePlaysPausesSeeksAndSteps) {
    const test::RigTake rt = test::rig_take(rig(), 600);  // 5 s
    Latest latest;
    live::PlayerOptions po;
    po.face = face();
    po.source = "generated";
    live::Player player(rt.take, po, [&](std::shared_ptr<const ViewState> s) { latest.set(std::move(s)); });
    EXPECT_TRUE(player.face_note().empty()) << player.face_note();
    player.start();
    ASSERT_TRUE(latest.wait([](const ViewState& s) { return s.position > 30; })) << "did not play";
    player.set_playing(false);
    ASSERT_TRUE(latest.wait([](const ViewState& s) { return !s.playing; }));
    player.seek(400);
    auto s = latest.wait([](const ViewState& v) { return v.position == 400; });
    ASSERT_TRUE(s) << "seek while paused did not show frame 400";
    EXPECT_EQ(s->frame_index, rt.take.frames[400].index);
    EXPECT_EQ(s->frame_count, 600);
    ASSERT_TRUE(s->mesh && s->V);
    player.step(3);
    ASSERT_TRUE(latest.wait([](const ViewState& v) { return v.position == 403; }));
    player.step(-10);
    ASSERT_TRUE(latest.wait([](const ViewState& v) { return v.position == 393; }));
    player.stop();
    EXPECT_GT(player.frames_processed(), 30);
}

TEST(LivePlayer, LoopbackFeedDrivesTheFaceWithTheMarkers) {
    const test::RigTake rt = test::rig_take(rig(), 360, 120, false);
    capture::ServerOptions so;
    so.port = 0;
    so.loop = true;
    so.log = [](const std::string&) {};
    capture::ViconServer server(capture::take_script(rt.take, "face"), so);
    server.start();
    Latest latest;
    live::PlayerOptions po;
    po.face = face();
    live::Player player("127.0.0.1", server.port(), po, [&](std::shared_ptr<const ViewState> s) { latest.set(std::move(s)); });
    player.start();
    // Two published states far apart in the jaw cycle: the lower-lip vertices move with the
    // lower-lip marker, in capture space.
    const int lip = rig().layout.indices_in(MarkerGroup::LipLower).at(0);
    const int v = *rig().layout[lip].vertex;
    auto a = latest.wait([](const ViewState& s) { return s.V != nullptr && s.feed.received > 10; });
    ASSERT_TRUE(a);
    auto b = latest.wait([&](const ViewState& s) {
        return s.V && (s.markers.row(lip) - a->markers.row(lip)).norm() > 3;
    });
    player.stop();
    server.stop();
    ASSERT_TRUE(b) << "the lower lip never moved 3 mm";
    auto placed = [&](const ViewState& s) {
        return Eigen::Vector3d(*s.mesh_pose * Eigen::Vector3d(s.V->row(v).cast<double>().transpose()));
    };
    EXPECT_LT((placed(*a) - Eigen::Vector3d(a->markers.row(lip).transpose())).norm(), 1.5);
    EXPECT_LT((placed(*b) - Eigen::Vector3d(b->markers.row(lip).transpose())).norm(), 1.5);
    EXPECT_GT((placed(*b) - placed(*a)).norm(), 2.5);
    EXPECT_TRUE(b->feed.live);
}

TEST(LivePlayer, LoopbackRunMeasuresTheLivePath) {
    const test::RigTake rt = test::rig_take(rig(), 240, 120, true);
    live::PlayerOptions po;
    po.face = face();
    // 3 s: under the sanitizers setting up the face takes a good part of a second.
    const live::LoopbackReport r = live::run_loopback(rt.take, po, 3.0);
    EXPECT_TRUE(r.face_note.empty()) << r.face_note;
    EXPECT_GT(r.run.frames, 100);
    EXPECT_GT(r.states, 10);
    EXPECT_GT(r.published.count, 10);
    EXPECT_GT(r.published.p99_ms, 0);
    EXPECT_GE(r.published.p99_ms, r.published.p50_ms);
}

// A pedal's commands (PlayerOptions::commands, as `view --feed --trigger` feeds them): start
// records the feed, mark puts a C3D event "Mark" into the recording at the frame it came
// with, stop closes the file. Scripted by the number of polls (one a frame).
TEST(LivePlayer, PedalCommandsRecordAndMarkTheFeed) {
    const auto dir = test::temp_dir("player_pedal");
    const test::RigTake rt = test::rig_take(rig(), 360, 120, false);
    capture::ServerOptions so;
    so.port = 0;
    so.loop = true;
    so.log = [](const std::string&) {};
    capture::ViconServer server(capture::take_script(rt.take, "face"), so);
    server.start();
    live::PlayerOptions po;
    po.record_path = dir / "pedal.c3d";
    std::atomic<int> polls{0};
    po.commands = [&polls]() -> std::vector<TakeCommand> {
        const int k = polls.fetch_add(1);
        if (k == 10) return {TakeCommand::start};
        if (k == 70) return {TakeCommand::mark};
        if (k == 130) return {TakeCommand::mark};
        if (k == 190) return {TakeCommand::stop};
        return {};
    };
    live::Player player("127.0.0.1", server.port(), po, [](std::shared_ptr<const ViewState>) {});
    player.start();
    for (int i = 0; i < 1000 && polls.load() < 200; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(10));
    player.stop();
    server.stop();
    ASSERT_GE(polls.load(), 200) << "the feed did not deliver 200 frames";
    ASSERT_TRUE(player.record_error().empty()) << player.record_error();
    const Take rec = replay::read_c3d(dir / "pedal.c3d");
    // Started at poll 10, stopped at 190: 180 frames, the marks 60 and 120 frames in.
    EXPECT_NEAR(static_cast<double>(rec.frame_count()), 180, 2);
    ASSERT_EQ(rec.events.size(), 2u);
    EXPECT_EQ(rec.events[0].label, "Mark");
    EXPECT_NEAR(rec.events[0].time_s, 60 / 120.0, 2 / 120.0);
    EXPECT_NEAR(rec.events[1].time_s, 120 / 120.0, 2 / 120.0);
}
