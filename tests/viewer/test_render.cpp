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

namespace {

// The back half (z < 0) of an ellipsoid: a cup open towards +z, the default camera's side.
ViewState cup_scene(bool flip_winding) {
    Mesh full = test::ellipsoid_mesh(60, 60, 60, 32, 48);
    Mesh cup;
    cup.V = full.V;
    std::vector<Eigen::Vector3i> kept;
    for (Eigen::Index f = 0; f < full.F.rows(); ++f) {
        double z = (full.V.row(full.F(f, 0)) + full.V.row(full.F(f, 1)) + full.V.row(full.F(f, 2)))(2) / 3.0;
        if (z < 0) kept.emplace_back(full.F(f, 0), flip_winding ? full.F(f, 2) : full.F(f, 1),
                                     flip_winding ? full.F(f, 1) : full.F(f, 2));
    }
    cup.F.resize(static_cast<Eigen::Index>(kept.size()), 3);
    for (size_t i = 0; i < kept.size(); ++i) cup.F.row(static_cast<Eigen::Index>(i)) = kept[i].transpose();
    ViewState s;
    s.mesh = std::make_shared<Mesh>(cup);
    return s;
}

double mean_grey(const Image& im, int x0, int y0, int x1, int y1) {
    double sum = 0;
    for (int y = y0; y < y1; ++y)
        for (int x = x0; x < x1; ++x) {
            const auto* p = im.pixel(x, y);
            sum += (p[0] + p[1] + p[2]) / 3.0;
        }
    return sum / ((x1 - x0) * (y1 - y0));
}

}  // namespace

TEST(OffscreenRender, InsideOfAnOpenMeshIsDarkOutsideIsSkin) {
    MOFRAG_DISPLAY_OR_SKIP();
    OffscreenRenderer r(200, 200);
    Camera front;  // looks along -z into the open cup: its inside (back faces) fills the centre
    front.distance_mm = 400;
    Camera behind = front;  // from -z the same faces are seen from outside
    behind.yaw_deg = 180;
    for (bool flip : {false, true}) {  // the outward side is found from the geometry, not assumed
        ViewState s = cup_scene(flip);
        Image inside = r.render(s, front, RenderOptions{});
        Image outside = r.render(s, behind, RenderOptions{});
        const double in = mean_grey(inside, 85, 85, 115, 115), out = mean_grey(outside, 85, 85, 115, 115);
        EXPECT_LT(in, 60) << "flip " << flip;
        EXPECT_GT(out, 100) << "flip " << flip;
        const auto* p = inside.pixel(100, 100);
        EXPECT_GT(p[0], p[2]) << "the cavity is a dark red, not the grey background";
    }
}

TEST(OffscreenRender, ControlSurfaceOverlayDrawsWhereThePatchIs) {
    MOFRAG_DISPLAY_OR_SKIP();
    // One flat cubic sub-patch in the z = 0 plane: corners (-50,-50), (50,-50), (0,50) mm,
    // control points at the barycentric combinations i/3, j/3, k/3 of the corners.
    ViewState s;
    const Eigen::Vector3f c0(-50, -50, 0), c1(50, -50, 0), c2(0, 50, 0);
    const int E[10][3] = {{3, 0, 0}, {2, 1, 0}, {2, 0, 1}, {1, 2, 0}, {1, 1, 1},
                          {1, 0, 2}, {0, 3, 0}, {0, 2, 1}, {0, 1, 2}, {0, 0, 3}};
    Eigen::Matrix<float, 10, 3> b;
    for (int k = 0; k < 10; ++k)
        b.row(k) = ((E[k][0] * c0 + E[k][1] * c1 + E[k][2] * c2) / 3.f).transpose();
    s.surface = std::make_shared<std::vector<Eigen::Matrix<float, 10, 3>>>(1, b);
    Camera cam;
    cam.distance_mm = 400;
    OffscreenRenderer r(200, 200);
    RenderOptions off;
    RenderOptions on;
    on.control_surface = true;
    Image a = r.render(s, cam, off), im = r.render(s, cam, on);
    // Pixels that changed lie inside the triangle's projection (pinhole, f = 100 / tan 15°).
    const double f = 100.0 / std::tan(15.0 * M_PI / 180.0);
    auto px = [&](const Eigen::Vector3f& p) { return Eigen::Vector2d(100 + f * p.x() / 400.0, 100 - f * p.y() / 400.0); };
    const Eigen::Vector2d p0 = px(c0), p1 = px(c1), p2 = px(c2);
    auto inside = [&](double x, double y) {  // with a 2-pixel margin for line width
        auto edge = [&](const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
            Eigen::Vector2d d = b - a, n(-d.y(), d.x());
            return n.normalized().dot(Eigen::Vector2d(x, y) - a);
        };
        const double e0 = edge(p0, p1), e1 = edge(p1, p2), e2 = edge(p2, p0);
        return (e0 >= -2 && e1 >= -2 && e2 >= -2) || (e0 <= 2 && e1 <= 2 && e2 <= 2);
    };
    int changed = 0, outside = 0;
    for (int y = 0; y < 200; ++y)
        for (int x = 0; x < 200; ++x) {
            const auto* p = a.pixel(x, y);
            const auto* q = im.pixel(x, y);
            if (std::abs(p[0] - q[0]) + std::abs(p[1] - q[1]) + std::abs(p[2] - q[2]) > 30) {
                ++changed;
                if (!inside(x + 0.5, y + 0.5)) ++outside;
            }
        }
    EXPECT_GT(changed, 200);  // three edges of ~110 px plus interior iso-lines
    EXPECT_EQ(outside, 0);
    // Interior iso-lines cross the row through the triangle's centroid: the overlay is the
    // tessellated patch, not just its outline.
    const Eigen::Vector2d centre = (p0 + p1 + p2) / 3.0;
    int row_hits = 0;
    for (int x = static_cast<int>(p0.x()) + 8; x < static_cast<int>(p1.x()) - 8; ++x) {
        const auto* p = a.pixel(x, static_cast<int>(centre.y()));
        const auto* q = im.pixel(x, static_cast<int>(centre.y()));
        row_hits += std::abs(p[0] - q[0]) + std::abs(p[1] - q[1]) + std::abs(p[2] - q[2]) > 30;
    }
    EXPECT_GT(row_hits, 0);
}
