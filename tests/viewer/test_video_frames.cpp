// The reference video's frame reader on generated videos whose frames show their own index
// (tests/viewer/coded_video.h): sequential reads, seeks back and forth, scaling and
// letterboxing, and files that are not videos.
#include <gtest/gtest.h>

#include "coded_video.h"
#include "core/error.h"
#include "tests/support/test_support.h"
#include "viewer/video_frames.h"

using namespace mofrag;
namespace fs = std::filesystem;

namespace {

int code_of(const viewer::Image& im) { return test::read_code(im, 0, 0, im.width, im.height); }

void reads_every_frame_in_any_order(const fs::path& video) {
    viewer::VideoFrameReader r(video);
    EXPECT_EQ(r.width(), 320);
    EXPECT_EQ(r.height(), 240);
    EXPECT_EQ(r.frame_count(), 60);
    viewer::Image im;
    for (int i = 0; i < 60; ++i) {  // sequential
        ASSERT_TRUE(r.read(i, im)) << i;
        EXPECT_EQ(code_of(im), i);
    }
    // Backwards, long jumps forward, short skips forward, the same frame twice.
    for (int i : {59, 0, 41, 40, 3, 10, 11, 25, 25, 58, 1}) {
        ASSERT_TRUE(r.read(i, im)) << i;
        EXPECT_EQ(code_of(im), i) << "after a jump to " << i;
    }
    EXPECT_FALSE(r.read(60, im));  // past the end
    EXPECT_FALSE(r.read(-1, im));
    ASSERT_TRUE(r.read(7, im));  // and it recovers
    EXPECT_EQ(code_of(im), 7);
}

}  // namespace

TEST(VideoFrameReader, MjpegAviInAnyOrder) {
    const auto dir = test::temp_dir("vfr");
    ASSERT_TRUE(test::write_coded_video(dir / "v.avi", 60));
    reads_every_frame_in_any_order(dir / "v.avi");
}

TEST(VideoFrameReader, Mpeg4Mp4InAnyOrder) {
    const auto dir = test::temp_dir("vfr");
    ASSERT_TRUE(test::write_coded_video(dir / "v.mp4", 60));
    reads_every_frame_in_any_order(dir / "v.mp4");
}

TEST(VideoFrameReader, ScalesDownToFitAndLetterboxes) {
    const auto dir = test::temp_dir("vfr");
    ASSERT_TRUE(test::write_coded_video(dir / "v.avi", 20));
    viewer::VideoFrameReader r(dir / "v.avi");
    viewer::Image im;
    ASSERT_TRUE(r.read(13, im, 160, 1000));  // width-limited, aspect kept
    EXPECT_EQ(im.width, 160);
    EXPECT_EQ(im.height, 120);
    EXPECT_EQ(code_of(im), 13);
    ASSERT_TRUE(r.read(13, im, 1000, 1000));  // never scaled up
    EXPECT_EQ(im.width, 320);
    // 4:3 into a 320 × 360 half frame: 320 × 240 with 60-pixel black bars above and below.
    ASSERT_TRUE(r.read_letterboxed(5, 320, 360, im));
    ASSERT_EQ(im.width, 320);
    ASSERT_EQ(im.height, 360);
    EXPECT_EQ(test::read_code(im, 0, 60, 320, 240), 5);
    for (int y : {0, 30, 58, 302, 330, 359})
        for (int x : {0, 160, 319}) {
            const auto* p = im.pixel(x, y);
            EXPECT_EQ(p[0] + p[1] + p[2], 0) << x << "," << y;
        }
    // Scaled up into a wide frame: pillar-boxed, 480 × 360 in the middle of 640 × 360.
    ASSERT_TRUE(r.read_letterboxed(9, 640, 360, im));
    EXPECT_EQ(test::read_code(im, 80, 0, 480, 360), 9);
    EXPECT_EQ(im.pixel(40, 180)[0], 0);
    EXPECT_EQ(im.pixel(600, 180)[0], 0);
}

TEST(VideoFrameReader, NotAVideoIsOneLine) {
    const auto dir = test::temp_dir("vfr");
    test::write_file(dir / "text.mp4", "not a video\n");
    ASSERT_TRUE(test::write_coded_video(dir / "v.avi", 20));
    test::write_file(dir / "cut.avi", test::read_file(dir / "v.avi").substr(0, 2000));
    for (const fs::path& p : {dir / "missing.avi", dir / "text.mp4", dir / "cut.avi", dir}) {
        try {
            viewer::VideoFrameReader r(p);
            ADD_FAILURE() << p << " opened";
        } catch (const IoError& e) {
            const std::string what = e.what();
            EXPECT_NE(what.find(p.filename().string()), std::string::npos) << what;
            EXPECT_EQ(what.find('\n'), std::string::npos) << what;
        }
    }
}
