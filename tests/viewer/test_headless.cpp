// Off-screen rendering with no window system: this executable removes DISPLAY and
// WAYLAND_DISPLAY before anything else runs (CTest also starts it without them), so the
// renderer has to find EGL's surfaceless platform on its own.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <optional>

#include "scene.h"
#include "viewer/offscreen.h"

using namespace mofrag;
using namespace mofrag::viewer;

namespace {

// Distance along the ray o + t d (t > 0) to the ellipsoid x²/a² + y²/b² + z²/c² = 1, if it is hit.
std::optional<double> ray_ellipsoid(const Eigen::Vector3d& o, const Eigen::Vector3d& d, const Eigen::Vector3d& axes) {
    const Eigen::Vector3d os = o.cwiseQuotient(axes), ds = d.cwiseQuotient(axes);
    const double A = ds.squaredNorm(), B = 2 * os.dot(ds), C = os.squaredNorm() - 1;
    const double disc = B * B - 4 * A * C;
    if (disc < 0) return std::nullopt;
    const double t = (-B - std::sqrt(disc)) / (2 * A);
    if (t <= 0) return std::nullopt;
    return t;
}

}  // namespace

TEST(OffscreenRender, HeadlessEllipsoidFillsItsClosedFormSilhouette) {
    ASSERT_EQ(std::getenv("DISPLAY"), nullptr);
    ASSERT_EQ(std::getenv("WAYLAND_DISPLAY"), nullptr);
    const Eigen::Vector3d axes(75, 100, 70);
    ViewState s;
    s.mesh = std::make_shared<Mesh>(test::ellipsoid_mesh(axes.x(), axes.y(), axes.z(), 48, 64));
    Camera c;  // eye at (0, 0, 400) looking along -z, +y up, 30° vertical field of view
    c.distance_mm = 400;
    RenderOptions o;
    o.markers = o.triangulation = o.head_axes = false;
    const int W = 240, H = 180;
    OffscreenRenderer r(W, H);
    EXPECT_TRUE(r.headless());
    const std::string renderer = r.gl_renderer();
    EXPECT_FALSE(renderer.empty());
    RecordProperty("gl_renderer", renderer);
    std::printf("GL_RENDERER: %s\n", renderer.c_str());
    const Image im = r.render(s, c, o);
    ASSERT_EQ(im.width, W);
    ASSERT_EQ(im.height, H);
    if (const char* dump = std::getenv("MOFRAG_VIEWER_DUMP")) write_png(std::string(dump) + "/headless.png", im);

    // Pinhole rays through pixel centres against the ellipsoid shrunk and grown by 3 %
    // (the tessellation and the pixel grid stay well inside that margin).
    const double t = std::tan(15.0 * M_PI / 180.0), aspect = static_cast<double>(W) / H;
    const Eigen::Vector3d eye(0, 0, 400);
    const std::array<int, 3> bg = {static_cast<int>(std::lround(o.background[0] * 255)),
                                   static_cast<int>(std::lround(o.background[1] * 255)),
                                   static_cast<int>(std::lround(o.background[2] * 255))};
    int inside = 0, inside_skin = 0, outside = 0, outside_bg = 0;
    for (int y = 0; y < H; y += 2)
        for (int x = 0; x < W; x += 2) {
            const Eigen::Vector3d d(((x + 0.5) / W * 2 - 1) * t * aspect, (1 - (y + 0.5) / H * 2) * t, -1);
            const auto* p = im.pixel(x, y);
            if (ray_ellipsoid(eye, d, 0.97 * axes)) {
                ++inside;
                inside_skin += p[0] > p[2] + 3;  // skin is red over blue; the background is the reverse
            } else if (!ray_ellipsoid(eye, d, 1.03 * axes)) {
                ++outside;
                outside_bg += std::abs(p[0] - bg[0]) <= 2 && std::abs(p[1] - bg[1]) <= 2 && std::abs(p[2] - bg[2]) <= 2;
            }
        }
    // The silhouette's half-height is about 100 / 400 / tan 15° of the image: a good share of it.
    EXPECT_GT(inside, 1500);
    EXPECT_GT(outside, 1500);
    EXPECT_EQ(inside_skin, inside);
    EXPECT_EQ(outside_bg, outside);
}

TEST(OffscreenRender, HeadlessWhenTheDisplayCannotBeOpened) {
    // A display number with no server behind it: GLFW fails, EGL takes over.
    int n = 4093;
    while (std::filesystem::exists("/tmp/.X11-unix/X" + std::to_string(n))) ++n;
    setenv("DISPLAY", (":" + std::to_string(n)).c_str(), 1);
    std::optional<OffscreenRenderer> r;
    EXPECT_NO_THROW(r.emplace(64, 48));
    unsetenv("DISPLAY");
    ASSERT_TRUE(r);
    EXPECT_TRUE(r->headless());
    RenderOptions o;
    o.background = {0.5f, 0.25f, 0.0f};
    const Image im = r->render(ViewState{}, Camera{}, o);
    const auto* p = im.pixel(30, 20);
    EXPECT_NEAR(p[0], 128, 1);
    EXPECT_NEAR(p[1], 64, 1);
    EXPECT_NEAR(p[2], 0, 1);
}

TEST(OffscreenRender, HeadlessRenderersCanLiveSideBySide) {
    // The surfaceless display is shared: closing one renderer must not break another.
    auto a = std::make_unique<OffscreenRenderer>(32, 32);
    OffscreenRenderer b(32, 32);
    a.reset();
    RenderOptions o;
    o.background = {0.0f, 1.0f, 0.0f};
    const Image im = b.render(ViewState{}, Camera{}, o);
    EXPECT_EQ(im.pixel(5, 5)[1], 255);
    EXPECT_EQ(im.pixel(5, 5)[0], 0);
}

int main(int argc, char** argv) {
    // Before any library can look at them or start a thread.
    unsetenv("DISPLAY");
    unsetenv("WAYLAND_DISPLAY");
    ::testing::InitGoogleTest(&argc, argv);
    return RUN_ALL_TESTS();
}
