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

namespace {

// 35° about an oblique axis and about 1.1 m of translation: mesh space → display space.
Eigen::Isometry3d far_pose() {
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = Eigen::AngleAxisd(35.0 * M_PI / 180.0, Eigen::Vector3d(1, 2, 0.5).normalized()).toRotationMatrix();
    T.translation() << 620, -480, 750;
    return T;
}

// One flat cubic patch per control triangle, lifted 3 mm off the corners' plane in its
// middle (b111), in the same space as `P`.
std::vector<Eigen::Matrix<float, 10, 3>> patches_over(const Positions& P, const Eigen::MatrixX3i& T) {
    const int E[10][3] = {{3, 0, 0}, {2, 1, 0}, {2, 0, 1}, {1, 2, 0}, {1, 1, 1},
                          {1, 0, 2}, {0, 3, 0}, {0, 2, 1}, {0, 1, 2}, {0, 0, 3}};
    std::vector<Eigen::Matrix<float, 10, 3>> out;
    for (Eigen::Index t = 0; t < T.rows(); ++t) {
        const Eigen::Vector3d c0 = P.row(T(t, 0)), c1 = P.row(T(t, 1)), c2 = P.row(T(t, 2));
        const Eigen::Vector3d lift = 3.0 * (c1 - c0).cross(c2 - c0).normalized();
        Eigen::Matrix<float, 10, 3> b;
        for (int k = 0; k < 10; ++k)
            b.row(k) = ((E[k][0] * c0 + E[k][1] * c1 + E[k][2] * c2) / 3.0 + (k == 4 ? lift : Eigen::Vector3d::Zero()))
                           .transpose()
                           .cast<float>();
        out.push_back(b);
    }
    return out;
}

// The ellipsoid scene with a deformed V and a control surface, built in mesh space.
// `posed`: V and the surface stay in mesh space and mesh_pose places them. `baked`: the same
// V and surface transformed on the CPU (double precision), no pose. Markers and the head
// pose are display space in both.
struct PosedAndBaked {
    viewer::ViewState posed, baked;
};

PosedAndBaked posed_and_baked(const Eigen::Isometry3d& pose) {
    ViewState s = test::ellipsoid_scene();
    const Positions mesh_markers = s.markers;
    Eigen::MatrixX3d V = s.mesh->V;
    for (Eigen::Index i = 0; i < V.rows(); ++i)  // a smile-like bulge, so that V is not the rest shape
        V(i, 2) += 6.0 * std::exp(-((V(i, 0) * V(i, 0)) / 900.0 + ((V(i, 1) + 40) * (V(i, 1) + 40)) / 200.0));
    const auto surface = patches_over(mesh_markers, s.layout->triangles);

    PosedAndBaked out{s, s};
    for (Eigen::Index i = 0; i < s.markers.rows(); ++i)
        out.posed.markers.row(i) = (pose * Eigen::Vector3d(mesh_markers.row(i))).transpose();
    out.baked.markers = out.posed.markers;
    out.posed.head_pose = out.baked.head_pose = pose;

    out.posed.V = std::make_shared<Eigen::MatrixX3f>(V.cast<float>());
    out.posed.surface = std::make_shared<std::vector<Eigen::Matrix<float, 10, 3>>>(surface);
    out.posed.mesh_pose = pose;

    Eigen::MatrixX3d baked_V(V.rows(), 3);
    for (Eigen::Index i = 0; i < V.rows(); ++i) baked_V.row(i) = (pose * Eigen::Vector3d(V.row(i))).transpose();
    out.baked.V = std::make_shared<Eigen::MatrixX3f>(baked_V.cast<float>());
    auto baked_surface = surface;
    for (auto& b : baked_surface)
        for (int k = 0; k < 10; ++k) b.row(k) = (pose * b.row(k).transpose().cast<double>()).cast<float>().transpose();
    out.baked.surface = std::make_shared<std::vector<Eigen::Matrix<float, 10, 3>>>(baked_surface);
    return out;
}

struct ImageDifference {
    double mean = 0;    ///< mean over pixels of the largest channel difference, 0..255
    int over = 0;       ///< pixels whose largest channel difference exceeds the threshold
};

ImageDifference difference(const Image& a, const Image& b, int threshold) {
    ImageDifference d;
    for (int y = 0; y < a.height; ++y)
        for (int x = 0; x < a.width; ++x) {
            int m = 0;
            for (int k = 0; k < 3; ++k) m = std::max(m, std::abs(a.pixel(x, y)[k] - b.pixel(x, y)[k]));
            d.mean += m;
            d.over += m > threshold;
        }
    d.mean /= static_cast<double>(a.width) * a.height;
    return d;
}

}  // namespace

TEST(MeshPose, FramingMatchesPreTransformedVertices) {
    const PosedAndBaked p = posed_and_baked(far_pose());
    const Camera posed = Camera::framing(p.posed), baked = Camera::framing(p.baked);
    EXPECT_LT((posed.target - baked.target).norm(), 0.01f);
    EXPECT_NEAR(posed.distance_mm, baked.distance_mm, 0.01f);
    // Without the pose the box would be the mesh-space one, a metre away.
    EXPECT_GT((posed.target - Camera::framing(test::ellipsoid_scene()).target).norm(), 900.f);
}

TEST(OffscreenRender, MeshPoseMatchesPreTransformedVertices) {
    MOFRAG_DISPLAY_OR_SKIP();
    const PosedAndBaked p = posed_and_baked(far_pose());
    OffscreenRenderer r(320, 240);
    RenderOptions o;
    o.control_surface = true;
    o.wireframe = true;
    // The posed state's framing (it looks at the face's front, which only the pose tells),
    // then one oblique view, each for both states.
    Camera oblique = Camera::framing(p.baked);
    oblique.yaw_deg = 40;
    oblique.pitch_deg = 20;
    const std::pair<Camera, Camera> views[] = {{Camera::framing(p.posed), Camera::framing(p.posed)}, {oblique, oblique}};
    for (const auto& [posed_camera, c] : views) {
        const Image posed = r.render(p.posed, posed_camera, o);
        const Image baked = r.render(p.baked, c, o);
        if (const char* dump = std::getenv("MOFRAG_VIEWER_DUMP")) {
            const std::string tag = std::to_string(static_cast<int>(c.yaw_deg));
            write_png(std::string(dump) + "/pose_posed_" + tag + ".png", posed);
            write_png(std::string(dump) + "/pose_baked_" + tag + ".png", baked);
        }
        // The scene fills the view: shaded skin and the orange surface iso-lines are there.
        EXPECT_GT(test::grey_variance(baked, 100, 60, 220, 180), 20.0);
        EXPECT_GT(test::pixels_like(baked, {0.98f, 0.62f, 0.18f}, 0.04), 100);
        const ImageDifference d = difference(posed, baked, 40);
        EXPECT_LT(d.mean, 0.1) << "yaw " << c.yaw_deg;
        EXPECT_LT(d.over, 20) << "yaw " << c.yaw_deg;  // a few edge pixels of 76 800 may round the other way
        // The comparison can tell: the same state drawn without its pose is far off.
        ViewState unposed = p.posed;
        unposed.mesh_pose.reset();
        EXPECT_GT(difference(r.render(unposed, c, o), baked, 40).over, 2000) << "yaw " << c.yaw_deg;
    }
}

namespace {

// Mean pixel (x, y) of the pixels coloured like `rgb` (see pixels_like); (-1, -1) if none.
Eigen::Vector2d centroid_like(const Image& im, const std::array<float, 3>& rgb, int* count) {
    const double ts = rgb[0] + rgb[1] + rgb[2];
    Eigen::Vector2d sum = Eigen::Vector2d::Zero();
    int n = 0;
    for (int y = 0; y < im.height; ++y)
        for (int x = 0; x < im.width; ++x) {
            const auto* p = im.pixel(x, y);
            const double s = p[0] + p[1] + p[2];
            if (s < 90) continue;
            double d = 0;
            for (int k = 0; k < 3; ++k) d = std::max(d, std::abs(p[k] / s - rgb[static_cast<size_t>(k)] / ts));
            if (d < 0.06) sum += Eigen::Vector2d(x, y), ++n;
        }
    *count = n;
    return n > 0 ? Eigen::Vector2d(sum / n) : Eigen::Vector2d(-1, -1);
}

// A take as the view sink publishes it: capture space, Z-up, about 2 m from the origin. The
// face looks along -Y: a cap of measured markers whose middle stands out towards -Y, 110 mm
// wide and 140 mm high; marked ones: high (filled), low (predicted), the subject's left
// (+X when looking along -Y with Z up; rejected) and the nose tip (occluded, drawn as a ring).
ViewState z_up_face(bool up_hint) {
    const Eigen::Vector3d c(1200, -800, 1500);
    std::vector<Eigen::Vector3d> P;
    std::vector<SampleState> st;
    auto cap = [&](double x, double z) {
        Eigen::Vector3d p = c;
        p.x() += x;
        p.y() -= std::sqrt(100.0 * 100.0 - x * x - z * z);
        p.z() += z;
        return p;
    };
    for (int i = -2; i <= 2; ++i)
        for (int j = -3; j <= 3; ++j) {
            if ((i == 0 && std::abs(j) == 3) || (i == 2 && j == 0) || (i == 0 && j == 0)) continue;
            P.push_back(cap(27.5 * i, 23.3 * j));
            st.push_back(SampleState::Measured);
        }
    P.push_back(cap(0, 70)), st.push_back(SampleState::Filled);       // high
    P.push_back(cap(0, -70)), st.push_back(SampleState::Predicted);   // low
    P.push_back(cap(55, 0)), st.push_back(SampleState::Rejected);     // the subject's left
    P.push_back(cap(0, 0)), st.push_back(SampleState::Occluded);      // nose tip
    ViewState s;
    s.markers.resize(static_cast<Eigen::Index>(P.size()), 3);
    for (size_t k = 0; k < P.size(); ++k) s.markers.row(static_cast<Eigen::Index>(k)) = P[k].transpose();
    s.state = st;
    if (up_hint) s.up = Eigen::Vector3d::UnitZ();
    return s;
}

}  // namespace

// Where the default camera puts a Z-up take, read from the pixels: from the front the high
// marker is above the low one and the subject's left is on the image's right; from the side
// (the subject's left) the high marker is still above the low one and the nose points left.
TEST(OffscreenRender, ZUpTakeIsSeenFromTheFrontAndTheSideUpright) {
    MOFRAG_DISPLAY_OR_SKIP();
    OffscreenRenderer r(320, 240);
    RenderOptions o;
    o.triangulation = o.head_axes = false;
    o.marker_radius_mm = 6;
    struct Case {
        bool hint;
        UpAxis up;
        const char* what;
    };
    for (const Case& k : {Case{true, UpAxis::Auto, "auto, the sink's Z-up"}, Case{false, UpAxis::Auto, "auto, shape"},
                          Case{false, UpAxis::Z, "--up-axis z"}}) {
        const ViewState s = z_up_face(k.hint);
        for (CameraView view : {CameraView::Front, CameraView::Side}) {
            const Image im = r.render(s, Camera::framing(s, k.up, view), o);
            if (const char* dump = std::getenv("MOFRAG_VIEWER_DUMP"))
                write_png(std::string(dump) + "/z_up_" + std::to_string(static_cast<int>(view)) + ".png", im);
            int nh = 0, nl = 0, nleft = 0, nn = 0;
            const Eigen::Vector2d high = centroid_like(im, state_color(SampleState::Filled), &nh);
            const Eigen::Vector2d low = centroid_like(im, state_color(SampleState::Predicted), &nl);
            const Eigen::Vector2d left = centroid_like(im, state_color(SampleState::Rejected), &nleft);
            const Eigen::Vector2d nose = centroid_like(im, state_color(SampleState::Occluded), &nn);
            const std::string where = std::string(k.what) + (view == CameraView::Front ? ", front" : ", side");
            ASSERT_GT(nh, 4) << where;
            ASSERT_GT(nl, 4) << where;
            ASSERT_GT(nleft, 4) << where;
            ASSERT_GT(nn, 2) << where;
            EXPECT_LT(high.y(), low.y() - 60) << where;           // image rows grow downwards
            EXPECT_NEAR(high.x(), low.x(), 10) << where;          // one above the other
            // Inside the image: the take is framed although it is 2 m from the origin.
            for (const auto& p : {high, low, left, nose})
                EXPECT_TRUE(p.x() > 5 && p.x() < 315 && p.y() > 5 && p.y() < 235) << where;
            if (view == CameraView::Front) {
                EXPECT_GT(left.x(), nose.x() + 40) << where;      // the subject's left on the image's right
                EXPECT_NEAR(nose.x(), high.x(), 10) << where;
            } else {
                EXPECT_LT(nose.x(), high.x() - 20) << where;      // the face looks to the image's left
            }
        }
    }
}

namespace {

// Mean chromaticity (r, g, b over their sum) of the rectangle [x0, x1) × [y0, y1).
Eigen::Vector3d mean_chroma(const Image& im, int x0, int y0, int x1, int y1) {
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    for (int y = y0; y < y1; ++y)
        for (int x = x0; x < x1; ++x) {
            const auto* p = im.pixel(x, y);
            const double s = std::max(1, p[0] + p[1] + p[2]);
            sum += Eigen::Vector3d(p[0] / s, p[1] / s, p[2] / s);
        }
    return sum / ((x1 - x0) * (y1 - y0));
}

Eigen::Vector3d chroma(const std::array<float, 3>& c) {
    const Eigen::Vector3d v(c[0], c[1], c[2]);
    return v / v.sum();
}

}  // namespace

// Parts named as teeth, gums or tongue (OBJ groups or materials) are drawn in their colours, the
// rest as skin: an ellipsoid whose right half is "M_Teeth" and whose lower left quarter is
// "M_GumsTongue", seen from the front.
TEST(OffscreenRender, TeethGumsAndTongueHaveTheirOwnColours) {
    MOFRAG_DISPLAY_OR_SKIP();
    EXPECT_EQ(part_color("M_Teeth"), part_color("lower_tooth"));
    EXPECT_EQ(part_color("M_GumsTongue"), part_color("Tongue"));
    EXPECT_EQ(part_color("M_Face"), kSkinColor);
    EXPECT_EQ(part_color(""), kSkinColor);
    EXPECT_NE(part_color("M_ScleraLeft"), kSkinColor);
    EXPECT_NE(part_color("teeth"), kSkinColor);
    EXPECT_NE(part_color("gums"), kSkinColor);
    Mesh m = test::ellipsoid_mesh(60, 60, 60, 48, 64);
    m.group_names = {"M_Face", "M_Teeth", "M_GumsTongue"};
    m.face_group.resize(m.F.rows());
    for (Eigen::Index f = 0; f < m.F.rows(); ++f) {
        const Eigen::RowVector3d c = (m.V.row(m.F(f, 0)) + m.V.row(m.F(f, 1)) + m.V.row(m.F(f, 2))) / 3.0;
        m.face_group[f] = c.x() > 0 ? 1 : (c.y() < 0 ? 2 : 0);
    }
    ViewState s;
    s.mesh = std::make_shared<Mesh>(m);
    Camera front;
    front.distance_mm = 400;
    OffscreenRenderer r(200, 200);
    RenderOptions o;
    o.markers = o.triangulation = o.head_axes = false;
    const Image im = r.render(s, front, o);
    if (const char* dump = std::getenv("MOFRAG_VIEWER_DUMP")) write_png(std::string(dump) + "/parts.png", im);
    // Quarter-way into each region (the image's y grows downwards).
    struct Region {
        int x0, y0;
        std::array<float, 3> rgb;
        const char* what;
    };
    const Region regions[] = {{128, 90, part_color("teeth"), "teeth"},
                              {62, 62, kSkinColor, "skin"},
                              {62, 118, part_color("gums"), "gums"}};
    const std::array<float, 3> all[] = {part_color("teeth"), kSkinColor, part_color("gums")};
    for (const Region& g : regions) {
        const Eigen::Vector3d c = mean_chroma(im, g.x0, g.y0, g.x0 + 12, g.y0 + 12);
        const double own = (c - chroma(g.rgb)).norm();
        for (const auto& other : all) {
            if (other == g.rgb) continue;
            EXPECT_LT(own, (c - chroma(other)).norm()) << g.what << " region looks like another part";
        }
        EXPECT_LT(own, 0.03) << g.what;
    }
}

namespace {

// An eyeball as a scanned head has it (the ICT FaceKit): a sclera shell (radius 50 mm) with the
// iris shell just inside it (47 mm), both whole spheres about the origin, and a tear-film sheet
// (lacrimal, transparent in the head's own materials) across its front at z = 55 mm.
Mesh eyeball_mesh() {
    const Mesh sclera = test::ellipsoid_mesh(50, 50, 50, 48, 64);
    const Mesh iris = test::ellipsoid_mesh(47, 47, 47, 48, 64);
    Mesh m;
    const Eigen::Index ns = sclera.V.rows(), ni = iris.V.rows();
    m.V.resize(ns + ni + 4, 3);
    m.V << sclera.V, iris.V, Eigen::MatrixX3d::Zero(4, 3);
    m.V.bottomRows(4) << -30, -30, 55, 30, -30, 55, 30, 30, 55, -30, 30, 55;
    m.F.resize(sclera.F.rows() + iris.F.rows() + 2, 3);
    m.F << sclera.F, iris.F.array() + static_cast<int>(ns), Eigen::MatrixX3i::Zero(2, 3);
    const int t = static_cast<int>(ns + ni);
    m.F.bottomRows(2) << t, t + 1, t + 2, t, t + 2, t + 3;
    m.group_names = {"M_ScleraLeft", "M_IrisLeft", "M_LacrimalFluid"};
    m.face_group.resize(m.F.rows());
    m.face_group.head(sclera.F.rows()).setConstant(0);
    m.face_group.segment(sclera.F.rows(), iris.F.rows()).setConstant(1);
    m.face_group.tail(2).setConstant(2);
    return m;
}

// Mean brightness (0..255) of the rectangle [x0, x1) × [y0, y1).
double mean_value(const Image& im, int x0, int y0, int x1, int y1) {
    double sum = 0;
    for (int y = y0; y < y1; ++y)
        for (int x = x0; x < x1; ++x) {
            const auto* p = im.pixel(x, y);
            sum += (p[0] + p[1] + p[2]) / 3.0;
        }
    return sum / ((x1 - x0) * (y1 - y0));
}

Image front_view_of(const Mesh& m) {
    ViewState s;
    s.mesh = std::make_shared<Mesh>(m);
    Camera front;
    front.distance_mm = 400;
    OffscreenRenderer r(200, 200);
    RenderOptions o;
    o.markers = o.triangulation = o.head_axes = false;
    return r.render(s, front, o);
}

}  // namespace

// An eyeball is drawn as an eye: seen from the front (the mesh's +Z), its middle is the pupil
// (black), the ring round it to 24° from the front the iris (brown, by the name), beyond it the
// sclera (white), although the iris shell lies inside the sclera's; the tear film in front of
// it is not drawn. At 400 mm with a 30° field of view the sphere's front is 1.07 px/mm: the
// pupil (to 9°, 7.8 mm) covers the middle 8 px, the iris 8-19 px from it, the sclera beyond.
TEST(OffscreenRender, EyesShowPupilIrisAndSclera) {
    MOFRAG_DISPLAY_OR_SKIP();
    EXPECT_TRUE(part_look("M_IrisLeft").eye);
    EXPECT_TRUE(part_look("Sclera").eye);
    EXPECT_FALSE(part_look("M_LacrimalFluid").drawn);
    EXPECT_FALSE(part_look("M_EyeOcclusion").drawn);
    EXPECT_FALSE(part_look("cornea").drawn);
    EXPECT_FALSE(part_look("M_Face").eye);
    const Image im = front_view_of(eyeball_mesh());
    if (const char* dump = std::getenv("MOFRAG_VIEWER_DUMP")) write_png(std::string(dump) + "/eye.png", im);
    EXPECT_LT(mean_value(im, 97, 97, 103, 103), 40) << "pupil";
    const Eigen::Vector3d iris = mean_chroma(im, 112, 97, 117, 103), sclera = mean_chroma(im, 133, 97, 138, 103);
    EXPECT_LT((iris - chroma(part_color("iris"))).norm(), 0.03);
    EXPECT_LT((sclera - chroma(part_color("sclera"))).norm(), 0.03);
    EXPECT_GT((iris - chroma(kSkinColor)).norm(), 0.1);
    EXPECT_GT((sclera - chroma(kSkinColor)).norm(), 0.05);
    EXPECT_GT(mean_value(im, 133, 97, 138, 103), 150) << "sclera is bright";
    EXPECT_LT(mean_value(im, 112, 97, 117, 103), 110) << "iris is darker";
}

// The OBJ's material colours (Mesh::group_diffuse, the .mtl's Kd) take the place of the
// names' colours: a blue iris and a grey sclera.
TEST(OffscreenRender, EyesTakeTheMaterialsDiffuseColours) {
    MOFRAG_DISPLAY_OR_SKIP();
    Mesh m = eyeball_mesh();
    const std::array<float, 3> blue{0.10f, 0.30f, 0.80f}, grey{0.70f, 0.70f, 0.70f};
    m.group_diffuse = {grey, blue, std::nullopt};
    const Image im = front_view_of(m);
    if (const char* dump = std::getenv("MOFRAG_VIEWER_DUMP")) write_png(std::string(dump) + "/eye_kd.png", im);
    const Eigen::Vector3d iris = mean_chroma(im, 112, 97, 117, 103), sclera = mean_chroma(im, 133, 97, 138, 103);
    EXPECT_LT((iris - chroma(blue)).norm(), 0.03);
    EXPECT_LT((sclera - chroma(grey)).norm(), 0.03);
    EXPECT_LT(mean_value(im, 97, 97, 103, 103), 40) << "pupil";
}
