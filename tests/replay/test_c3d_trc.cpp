// C3D -> TRC -> C3D: the marker data (labels, rate, positions, occlusion) survives a trip
// through the text format. Ground truth is the shared sample file itself.
#include <gtest/gtest.h>

#include "replay/c3d.h"
#include "replay/take_io.h"
#include "replay/trc.h"
#include "tests/support/test_support.h"

using namespace mofrag;
using namespace mofrag::replay;

TEST(C3dTrc, FacialCaptureThroughTrcAndBack) {
    MOFRAG_SHARED_DATA_OR_SKIP(p, "c3d/sample_29__Facial-Sing.c3d");
    C3dReadOptions o;
    o.warn = [](const std::string&) {};
    const Take a = read_c3d(p, o);
    const auto dir = test::temp_dir("c3dtrc");
    write_take(dir / "f.trc", a);
    const Take t = read_take(dir / "f.trc", o);
    write_take(dir / "f.c3d", t);
    const Take b = read_take(dir / "f.c3d", o);
    EXPECT_EQ(b.layout.names(), a.layout.names());
    EXPECT_EQ(b.rate_hz, a.rate_hz);
    EXPECT_EQ(b.units, a.units);
    ASSERT_EQ(b.frame_count(), a.frame_count());
    std::int64_t valid_a = 0, valid_b = 0;
    double worst = 0;
    for (std::size_t f = 0; f < a.frames.size(); ++f)
        for (int i = 0; i < a.marker_count(); ++i) {
            valid_a += a.frames[f].valid(i);
            valid_b += b.frames[f].valid(i);
            ASSERT_EQ(a.frames[f].valid(i), b.frames[f].valid(i)) << f << " " << i;
            if (a.frames[f].valid(i))
                worst = std::max(worst, (a.frames[f].P.row(i) - b.frames[f].P.row(i)).cwiseAbs().maxCoeff());
        }
    EXPECT_EQ(valid_a, valid_b);
    EXPECT_LT(worst, 1e-3);  // float positions through decimal text
}

TEST(C3dTrc, IntegerDecFileThroughTrc) {
    MOFRAG_SHARED_DATA_OR_SKIP(p, "c3d/sample_01__Eb015vi.c3d");
    C3dReadOptions o;
    o.warn = [](const std::string&) {};
    const Take a = read_c3d(p, o);
    const auto dir = test::temp_dir("c3dtrc");
    write_trc(dir / "e.trc", a);
    write_c3d(dir / "e.c3d", read_trc(dir / "e.trc"));
    const Take b = read_c3d(dir / "e.c3d", o);
    EXPECT_EQ(b.layout.names(), a.layout.names());
    ASSERT_EQ(b.frame_count(), 450);
    for (std::size_t f = 0; f < a.frames.size(); f += 7)
        for (int i = 0; i < a.marker_count(); ++i) {
            ASSERT_EQ(a.frames[f].valid(i), b.frames[f].valid(i));
            if (a.frames[f].valid(i)) {
                EXPECT_LT((a.frames[f].P.row(i) - b.frames[f].P.row(i)).norm(), 1e-3);
            }
        }
}
