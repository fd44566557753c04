// The take's first frame on the receiving clock: frames 100 Hz apart, each received late by
// a known delay; the estimate is the first frame's time less the least delay of the first
// second, whatever came later or out of the take.
#include <gtest/gtest.h>

#include "capture/first_frame_time.h"

using mofrag::capture::FirstFrameTime;

TEST(FirstFrameTime, LeastDelayedFrameOfTheFirstSecondDatesTheFirstFrame) {
    FirstFrameTime e;
    EXPECT_FALSE(e.time_s());
    // Frame 50 happened at 10 s: frame n at 10 + (n − 50) / 100. Delays: 30 ms for the first
    // frame (held up by the connection), 2 ms at frame 120, 1 ms at frame 160 (past the first
    // second: does not count), 5 ms elsewhere.
    for (int n = 50; n < 250; ++n) {
        const double delay = n == 50 ? 0.030 : n == 120 ? 0.002 : n == 160 ? 0.001 : 0.005;
        e.add(n, 10 + (n - 50) / 100.0 + delay, 100);
    }
    ASSERT_TRUE(e.time_s());
    EXPECT_NEAR(*e.time_s(), 10.002, 1e-9);
    EXPECT_EQ(e.first(), 50);
    // A frame numbered before the first and a rate of 0 change nothing.
    e.add(10, 0.0, 100);
    e.add(60, 0.0, 0);
    EXPECT_NEAR(*e.time_s(), 10.002, 1e-9);
    // A new take starts over: its first frame alone dates it.
    e.reset();
    EXPECT_FALSE(e.time_s());
    e.add(7, 3.5, 100);
    EXPECT_DOUBLE_EQ(*e.time_s(), 3.5);
    EXPECT_EQ(e.first(), 7);
}
