// Sources: a take paced on a manual clock, seeking, a session log written by the real writer
// (the packets the server encodes) read back, and synthesis folders.
#include <gtest/gtest.h>

#include <filesystem>

#include "capture/session_log.h"
#include "capture/vicon_frames.h"
#include "core/error.h"
#include "live/sources.h"
#include "replay/c3d.h"
#include "replay/wav.h"
#include "tests/live/fixture.h"
#include "tests/support/test_support.h"

using namespace mofrag;
namespace fs = std::filesystem;

namespace {
Take small_take(int frames = 30, double rate = 100) {
    Take t;
    t.layout = MarkerLayout::from_names({"A", "B", "C"});
    t.rate_hz = rate;
    t.first_frame = 7;
    for (int k = 0; k < frames; ++k) {
        MarkerFrame f(3);
        f.index = 7 + k;
        for (int i = 0; i < 3; ++i) f.set(i, Eigen::Vector3d(k, i, 1000));
        t.frames.push_back(f);
    }
    return t;
}
}  // namespace

TEST(LiveSources, PacedTakeHandsOutEachFrameWhenItIsDue) {
    ManualClock clock(5.0);
    live::Pacing p;
    p.paced = true;
    p.clock = &clock;
    p.sleep = false;
    live::TakeSource s(small_take(), p);  // origin: the clock at the first next() (5 s)
    auto f0 = s.next();
    ASSERT_TRUE(f0);
    EXPECT_EQ(f0->index, 7);
    EXPECT_DOUBLE_EQ(f0->source_time_s, 7 / 100.0);  // frame number / rate, as the feed client
    EXPECT_DOUBLE_EQ(f0->receive_time_s, 5.0);
    EXPECT_FALSE(s.next());  // frame 1 is due at 5.01
    clock.set(5.0099);
    EXPECT_FALSE(s.next());
    clock.set(5.0101);
    auto f1 = s.next();
    ASSERT_TRUE(f1);
    EXPECT_EQ(f1->index, 8);
    clock.set(6.0);  // late: the rest come at once, in order
    std::int64_t last = 8;
    while (auto f = s.next()) {
        EXPECT_EQ(f->index, last + 1);
        last = f->index;
    }
    EXPECT_EQ(last, 7 + 29);
    EXPECT_TRUE(s.finished());
}

TEST(LiveSources, SeekKeepsTheOriginOfAPacedTake) {
    ManualClock clock;
    live::Pacing p;
    p.paced = true;
    p.clock = &clock;
    p.origin_s = 0;
    p.sleep = false;
    live::TakeSource s(small_take(), p);
    s.seek(20);
    EXPECT_FALSE(s.next());  // row 20 is due at 0.2 s
    clock.set(0.2 + 1e-9);
    auto f = s.next();
    ASSERT_TRUE(f);
    EXPECT_EQ(f->index, 27);
    s.seek(1000);
    EXPECT_TRUE(s.finished());
    EXPECT_THROW(live::TakeSource(Take{}, p), UsageError);
}

TEST(LiveSources, SessionLogReplaysTheFramesItRecorded) {
    const fs::path dir = test::temp_dir("live_mfl");
    const Take t = small_take(40, 120);
    {
        capture::SessionLogWriter w(dir / "s.mfl", "127.0.0.1:801");
        std::vector<std::uint8_t> bytes;
        capture::encode_object_enums_packet(bytes);
        w.append(capture::LogRecordKind::Packet, 0.0, bytes.data(), bytes.size());
        capture::TakeFrameEncoder enc(t, "face", 120);
        for (int k = 0; k < t.frame_count(); ++k) {
            bytes.clear();
            enc.encode(k, bytes);
            w.append(capture::LogRecordKind::Packet, 0.5 + k / 120.0, bytes.data(), bytes.size());
        }
        const std::uint8_t junk[] = {0xde, 0xad, 0xbe, 0xef, 1, 2, 3};
        w.append(capture::LogRecordKind::Packet, 2.0, junk, sizeof junk);
    }
    ManualClock clock;
    live::Pacing p;
    p.paced = true;
    p.clock = &clock;
    p.origin_s = 0;
    p.sleep = false;
    live::SessionLogSource s(dir / "s.mfl", p);
    EXPECT_EQ(s.info().frames, 40);
    EXPECT_EQ(s.info().malformed, 1);
    EXPECT_EQ(s.info().feed, "127.0.0.1:801");
    EXPECT_EQ(s.layout().names(), t.layout.names());
    EXPECT_DOUBLE_EQ(s.rate_hz(), 120);
    int n = 0;
    while (!s.finished()) {
        auto f = s.next();
        if (!f) {
            clock.advance(0.001);
            continue;
        }
        // Due at its original receive time relative to the first frame's.
        EXPECT_GE(clock.now_s() + 1e-12, n / 120.0);
        EXPECT_EQ(f->index, t.frames[static_cast<size_t>(n)].index);
        for (int i = 0; i < 3; ++i)
            EXPECT_EQ(f->P.row(i), t.frames[static_cast<size_t>(n)].P.row(i)) << "frame " << n << " marker " << i;
        ++n;
    }
    EXPECT_EQ(n, 40);
    EXPECT_THROW(live::SessionLogSource(dir / "missing.mfl"), IoError);
}

TEST(LiveSources, SynthesisFolderGivesItsTakeAndItsAudio) {
    const fs::path dir = test::temp_dir("live_synth_dir");
    const Take t = small_take();
    replay::write_c3d(dir / "synth.c3d", t);
    Audio a;
    a.sample_rate = 16000;
    a.samples.assign(1600, 0.1f);
    replay::write_wav(dir / "synth.wav", a);
    const live::TakeInput in = live::load_take_input(dir);
    EXPECT_EQ(in.path.filename(), "synth.c3d");
    ASSERT_TRUE(in.audio);
    EXPECT_EQ(in.audio->filename(), "synth.wav");
    EXPECT_EQ(in.take.frame_count(), 30);
    EXPECT_THROW(live::load_take_input(dir / "nothing.c3d"), IoError);
    EXPECT_THROW(live::load_take_input(dir / "synth.wav"), UsageError);
}
