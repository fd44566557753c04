#include <gtest/gtest.h>

#include "core/error.h"
#include "core/marker_layout.h"
#include "core/mesh.h"
#include "core/take.h"
#include "core/timecode.h"

using namespace mofrag;

TEST(Timecode, AdvanceNonDrop) {
    Timecode tc;
    tc.hours = 1, tc.minutes = 59, tc.seconds = 59, tc.frames = 24;
    tc.standard = TimecodeStandard::PAL;
    tc.subframes_per_frame = 4;  // 100 Hz capture on 25 fps timecode
    // 4 capture frames = one timecode frame: rolls over the hour.
    Timecode t = advance_timecode(tc, 4, 100.0);
    EXPECT_EQ(t.hours, 2);
    EXPECT_EQ(t.minutes, 0);
    EXPECT_EQ(t.seconds, 0);
    EXPECT_EQ(t.frames, 0);
    EXPECT_EQ(t.subframe, 0);
    Timecode u = advance_timecode(tc, 3, 100.0);
    EXPECT_EQ(u.frames, 24);
    EXPECT_EQ(u.subframe, 3);
}

TEST(Timecode, DropFrameSkipsFrameNumbers) {
    Timecode tc;
    tc.minutes = 0, tc.seconds = 59, tc.frames = 29;
    tc.standard = TimecodeStandard::NTSCDrop;
    // One frame later is 00:01:00;02 (frames 0 and 1 dropped at minute 1).
    Timecode t = advance_timecode(tc, 1, 30000.0 / 1001.0);
    EXPECT_EQ(t.minutes, 1);
    EXPECT_EQ(t.seconds, 0);
    EXPECT_EQ(t.frames, 2);
    // ...but not at minute 10.
    tc.minutes = 9;
    t = advance_timecode(tc, 1, 30000.0 / 1001.0);
    EXPECT_EQ(t.minutes, 10);
    EXPECT_EQ(t.frames, 0);
    EXPECT_EQ(t.to_string(), "00:10:00;00");
}

TEST(Timecode, Parse) {
    auto tc = parse_timecode("10:20:30:12", TimecodeStandard::Film);
    ASSERT_TRUE(tc);
    EXPECT_EQ(tc->hours, 10);
    EXPECT_EQ(tc->frames, 12);
    EXPECT_FALSE(parse_timecode("10:20:30", TimecodeStandard::Film));
    EXPECT_FALSE(parse_timecode("25:00:00:00", TimecodeStandard::Film));
}

TEST(MarkerLayout, IdentityByName) {
    MarkerLayout a({{"m1", MarkerGroup::LipUpper, 3}, {"m2", MarkerGroup::Jig, {}}});
    EXPECT_FALSE(a.add({"m1", MarkerGroup::Other, {}}));
    EXPECT_EQ(a.index_of("m2"), 1);
    EXPECT_FALSE(a.index_of("m3"));
    EXPECT_EQ(a.indices_in(MarkerGroup::Jig), std::vector<int>{1});
    EXPECT_EQ(group_from_name("lip_lower"), MarkerGroup::LipLower);
    EXPECT_EQ(group_name(MarkerGroup::LipUpper), "lip_upper");
    EXPECT_FALSE(group_from_name("nostril"));
}

TEST(Take, ReorderMarkersByName) {
    Take t;
    t.layout = MarkerLayout::from_names({"a", "b", "c"});
    MarkerFrame f(3);
    f.set(0, {1, 0, 0});
    f.set(1, {2, 0, 0});
    f.set(2, {3, 0, 0});
    t.frames.push_back(f);
    auto missing = reorder_markers(t, MarkerLayout::from_names({"c", "x", "a"}));
    EXPECT_EQ(missing, std::vector<std::string>{"x"});
    EXPECT_EQ(t.frames[0].P(0, 0), 3);
    EXPECT_FALSE(t.frames[0].valid(1));
    EXPECT_EQ(t.frames[0].P(2, 0), 1);
}

TEST(Mesh, NormalsAndProblems) {
    Mesh m;
    m.V.resize(3, 3);
    m.V << 0, 0, 0, 1, 0, 0, 0, 1, 0;
    m.F.resize(1, 3);
    m.F << 0, 1, 2;
    EXPECT_EQ(mesh_problem(m), "");
    auto N = vertex_normals(m.V, m.F);
    EXPECT_NEAR(N(0, 2), 1.0, 1e-12);
    m.V(1, 1) = std::nan("");
    EXPECT_NE(mesh_problem(m).find("vertex 1"), std::string::npos);
    m.F.resize(0, 3);
    EXPECT_EQ(mesh_problem(m), "mesh has no faces");
}

TEST(Errors, FormatErrorMessage) {
    FormatError e("take.c3d", 1536, "POINT:LABELS has 12 entries, POINT:USED says 38");
    EXPECT_STREQ(e.what(), "take.c3d: byte 1536: POINT:LABELS has 12 entries, POINT:USED says 38");
}
