// record_feed over real TCP on 127.0.0.1: frames a recording that falls behind the feed
// loses to the client's full queue are counted and said, and a recording that keeps up
// loses none.
#include <gtest/gtest.h>

#include <chrono>
#include <thread>

#include "capture/feed_record.h"
#include "capture/vicon_server.h"
#include "replay/c3d.h"
#include "tests/support/test_support.h"

namespace mofrag::capture {
namespace {

constexpr std::int64_t kServed = 300;

Take served_take() {
    Take t;
    t.layout = MarkerLayout::from_names({"A", "B", "C"});
    t.rate_hz = 200;
    t.first_frame = 1;
    for (std::int64_t k = 0; k < kServed; ++k) {
        MarkerFrame f(3);
        f.index = k + 1;
        for (int i = 0; i < 3; ++i) f.set(i, Eigen::Vector3d(10.0 * i, static_cast<double>(k), 1000));
        t.frames.push_back(f);
    }
    return t;
}

// Records the served take until the feed has been silent for half a second; `slow_s` is
// how long the recording loop stalls each time round (a slow companion).
FeedRecordSummary record_served(const std::string& tag, int queue_frames, double slow_s) {
    ServerOptions so;
    so.port = 0;
    so.wait_client = true;
    so.queue_frames = 100000;  // the server keeps up: only the client's queue can overflow
    so.log = [](const std::string&) {};
    ViconServer server(take_script(served_take(), "Face"), so);
    server.start();
    FeedRecordOptions o;
    o.client.port = server.port();
    o.client.queue_frames = queue_frames;
    o.client.next_timeout_s = 0.05;
    o.client.log = [](const std::string&) {};
    o.out = test::temp_dir(tag) / "take.c3d";
    o.idle_s = 0.5;
    o.commands = [slow_s] {
        if (slow_s > 0) std::this_thread::sleep_for(std::chrono::duration<double>(slow_s));
        return std::vector<TakeCommand>{};
    };
    FeedRecordSummary s = record_feed(o);
    server.stop();
    return s;
}

TEST(FeedRecord, FramesLostToAFullQueueAreCountedAndSaid) {
    const FeedRecordSummary s = record_served("lost", 8, 0.02);  // 50 loops a second for 200 frames
    EXPECT_GT(s.frames_lost, 0);
    // Every served frame is either in the file or counted lost (written as an occluded gap).
    EXPECT_EQ(s.file.frames - s.file.gap_frames + s.frames_lost, kServed);
    const std::string w = lost_frames_warning(s.frames_lost, 8);
    EXPECT_NE(w.find(std::to_string(s.frames_lost) + " frames lost"), std::string::npos) << w;
    EXPECT_NE(w.find("queue of 8 frames"), std::string::npos) << w;
}

TEST(FeedRecord, ARecordingThatKeepsUpLosesNoFrame) {
    const FeedRecordSummary s = record_served("kept", 1024, 0);
    EXPECT_EQ(s.frames_lost, 0);
    EXPECT_EQ(s.file.frames, kServed);
    EXPECT_EQ(s.file.gap_frames, 0);
    EXPECT_EQ(lost_frames_warning(0, 1024), "");
}

}  // namespace
}  // namespace mofrag::capture
