#include <gtest/gtest.h>

#include <fstream>

#include "core/error.h"

#include "display.h"
#include "image_checks.h"
#include "scene.h"
#include "tests/support/test_support.h"
#include "viewer/offscreen.h"

using namespace mofrag;
using namespace mofrag::viewer;

TEST(OffscreenRender, FaceAndEveryMarkerStateAppear) {
    MOFRAG_DISPLAY_OR_SKIP();
    ViewState s = test::ellipsoid_scene();
    OffscreenRenderer r(320, 240);
    Image im = r.render(s, Camera::framing(s), RenderOptions{});
    if (const char* dump = std::getenv("MOFRAG_VIEWER_DUMP")) write_png(std::string(dump) + "/ellipsoid.png", im);
    ASSERT_EQ(im.width, 320);
    ASSERT_EQ(im.height, 240);
    // The mesh fills the middle of a framed view: shading gives a non-flat region.
    EXPECT_GT(test::grey_variance(im, 110, 70, 210, 170), 20.0);
    for (SampleState st : {SampleState::Measured, SampleState::Predicted, SampleState::Filled,
                           SampleState::Rejected, SampleState::Occluded})
        EXPECT_GT(test::pixels_like(im, state_color(st)), 4) << "state " << static_cast<int>(st);
}

TEST(OffscreenRender, BackgroundOnlyWithoutGeometryIsFlat) {
    MOFRAG_DISPLAY_OR_SKIP();
    ViewState empty;
    OffscreenRenderer r(64, 48);
    RenderOptions o;
    o.background = {0.5f, 0.25f, 0.0f};
    Image im = r.render(empty, Camera{}, o);
    EXPECT_EQ(test::grey_variance(im, 0, 0, 64, 48), 0.0);
    const auto* p = im.pixel(10, 10);
    EXPECT_NEAR(p[0], 128, 1);
    EXPECT_NEAR(p[1], 64, 1);
    EXPECT_NEAR(p[2], 0, 1);
}

TEST(OffscreenRender, MarkerLandsWhereTheCameraProjectsIt) {
    MOFRAG_DISPLAY_OR_SKIP();
    // One measured marker at a known point; closed-form pinhole projection gives its pixel.
    ViewState s;
    s.markers.resize(1, 3);
    s.markers.row(0) << 30, 20, 0;
    s.state = {SampleState::Measured};
    Camera c;
    c.target = Eigen::Vector3f::Zero();
    c.distance_mm = 400;
    c.fov_y_deg = 30;
    RenderOptions o;
    o.marker_radius_mm = 4;
    OffscreenRenderer r(200, 200);
    Image im = r.render(s, c, o);
    const double f = 100.0 / std::tan(15.0 * M_PI / 180.0);  // pixels, half-height / tan(fov/2)
    // The sprite is pulled towards the eye by its radius: depth 400 - 4 along the ray.
    const int px = static_cast<int>(std::lround(100 + f * 30 / 400.0));
    const int py = static_cast<int>(std::lround(100 - f * 20 / 400.0));
    const auto* p = im.pixel(px, py);
    EXPECT_GT(p[1], 100) << "no green marker at (" << px << ", " << py << ")";
    EXPECT_LT(p[0], p[1]);
    const auto* q = im.pixel(200 - px, 200 - py);  // mirror point: background
    EXPECT_LT(q[1], 60);
}

TEST(OffscreenRender, AllOccludedStillDrawsRings) {
    MOFRAG_DISPLAY_OR_SKIP();
    ViewState s = test::ellipsoid_scene();
    for (auto& st : s.state) st = SampleState::Occluded;
    OffscreenRenderer r(320, 240);
    Image im = r.render(s, Camera::framing(s), RenderOptions{});
    EXPECT_GT(test::pixels_like(im, state_color(SampleState::Occluded)), 20);
    EXPECT_EQ(test::pixels_like(im, state_color(SampleState::Measured)), 0);
}

TEST(OffscreenRender, PngRoundTripSize) {
    MOFRAG_DISPLAY_OR_SKIP();
    ViewState s = test::ellipsoid_scene();
    OffscreenRenderer r(100, 80);
    Image im = r.render(s, Camera::framing(s), RenderOptions{});
    auto path = test::temp_dir("png") / "x.png";
    write_png(path, im);
    ASSERT_TRUE(std::filesystem::exists(path));
    // PNG signature and IHDR width/height (big-endian) as the format defines them.
    std::ifstream in(path, std::ios::binary);
    unsigned char h[24];
    in.read(reinterpret_cast<char*>(h), 24);
    EXPECT_EQ(h[1], 'P');
    EXPECT_EQ((h[16] << 24) | (h[17] << 16) | (h[18] << 8) | h[19], 100);
    EXPECT_EQ((h[20] << 24) | (h[21] << 16) | (h[22] << 8) | h[23], 80);
}

TEST(OffscreenRender, BadSizeIsAUsageError) {
    EXPECT_THROW(OffscreenRenderer(0, 10), UsageError);
}
