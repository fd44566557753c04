// Render tracks: a take through the live path sampled at video times, a point cache shown as
// it is, and the inputs of a render job.
#include <gtest/gtest.h>

#include "core/error.h"
#include "live/faces.h"
#include "live/tracks.h"
#include "replay/c3d.h"
#include "replay/obj.h"
#include "replay/pc2.h"
#include "replay/wav.h"
#include "tests/live/fixture.h"
#include "tests/support/test_support.h"

using namespace mofrag;
using test::face;
using test::rig;
namespace fs = std::filesystem;

TEST(LiveTracks, TakeTrackShowsTheFrameOfEachVideoTime) {
    const test::RigTake rt = test::rig_take(rig(), 120, 120, true);
    live::TakeTrack track(rt.take, {}, face());
    EXPECT_TRUE(track.has_face());
    EXPECT_NEAR(track.duration_s(), 1.0, 1e-9);
    for (double t : {0.0, 0.25, 0.5, 0.999, 5.0}) {  // past the end: the last frame
        auto s = track.state_at(t);
        ASSERT_TRUE(s && s->mesh && s->V && s->mesh_pose);
        const std::int64_t row = std::min<std::int64_t>(119, static_cast<std::int64_t>(t * 120 + 1e-9));
        EXPECT_EQ(s->frame_index, rt.take.frames[static_cast<size_t>(row)].index) << t;
    }
    // A take the face does not fit draws markers only, and says why.
    Take other = rt.take;
    std::vector<std::string> names;
    for (int i = 0; i < rt.take.layout.size(); ++i) names.push_back("m" + std::to_string(i));
    other.layout = MarkerLayout::from_names(names);
    std::string note;
    live::TakeTrack markers_only(other, {}, face(), &note);
    EXPECT_FALSE(markers_only.has_face());
    EXPECT_NE(note.find("shares only 0"), std::string::npos) << note;
    EXPECT_THROW(live::TakeTrack(Take{}, {}, face()), UsageError);
}

TEST(LiveTracks, PointCacheAndItsRateFromTheAudio) {
    const fs::path dir = test::temp_dir("live_tracks");
    Mesh m = rig().neutral;
    replay::write_obj(dir / "n.obj", m);
    {
        replay::Pc2Writer w(dir / "c.pc2", m.vertex_count());
        for (int k = 0; k < 30; ++k) {
            Eigen::MatrixX3d V = m.V;
            V.col(0).array() += k;  // frame k moves k mm along x
            w.write(V);
        }
    }
    live::PointCacheTrack t(dir / "c.pc2", dir / "n.obj", 60);
    EXPECT_NEAR(t.duration_s(), 0.5, 1e-12);
    auto s = t.state_at(0.25);
    ASSERT_TRUE(s && s->V);
    EXPECT_NEAR((*s->V)(0, 0), m.V(0, 0) + 15, 1e-3);
    EXPECT_TRUE(t.mesh_only());
    Audio a;
    a.sample_rate = 16000;
    a.samples.assign(16000, 0.f);  // 1 s: the 30 frames spread over it
    replay::write_wav(dir / "c.wav", a);
    live::RenderRequest r;
    r.input = dir / "c.pc2";
    r.mesh = dir / "n.obj";
    live::RenderInputs in = live::prepare_render(r);
    EXPECT_NEAR(in.input_rate_hz, 30.0, 1e-9);
    ASSERT_TRUE(in.audio);
    EXPECT_NEAR(in.audio_s, 1.0, 1e-9);
    live::RenderRequest bad = r;
    bad.mesh.reset();
    EXPECT_THROW(live::prepare_render(bad), UsageError);
}
