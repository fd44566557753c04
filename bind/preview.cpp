#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "bind/bind.h"
#include "core/error.h"

namespace mofrag::bind {

namespace {

cv::Scalar group_colour(MarkerGroup g) {  // BGR
    switch (g) {
        case MarkerGroup::LipUpper: return {40, 40, 230};
        case MarkerGroup::LipLower: return {160, 40, 200};
        case MarkerGroup::Chin: return {40, 160, 240};
        case MarkerGroup::Jaw: return {0, 110, 160};
        case MarkerGroup::Cheek: return {60, 190, 60};
        case MarkerGroup::Nose: return {220, 160, 0};
        case MarkerGroup::Brow: return {200, 200, 0};
        case MarkerGroup::Forehead: return {230, 90, 30};
        case MarkerGroup::Jig: return {30, 30, 30};
        default: return {200, 200, 200};
    }
}

// One orthographic view: image axes (a → right, up → up), depth along `toward` (the viewer).
void draw_view(cv::Mat& img, const cv::Rect& box, const Mesh& mesh, const Eigen::MatrixX3d& N, const BindResult& r,
               const Eigen::Vector3d& a, const Eigen::Vector3d& up, const Eigen::Vector3d& toward,
               const Eigen::Vector3d& centre, double half_mm) {
    const double px = box.width / (2 * half_mm);
    cv::Mat depth(box.height, box.width, CV_64F, cv::Scalar(-1e300));
    cv::Mat view = img(box);
    auto project = [&](const Eigen::Vector3d& p, int* u, int* v) {
        *u = static_cast<int>(std::lround(box.width / 2.0 + (p - centre).dot(a) * px));
        *v = static_cast<int>(std::lround(box.height / 2.0 - (p - centre).dot(up) * px));
        return *u >= 0 && *v >= 0 && *u < box.width && *v < box.height;
    };
    const int splat = std::max(1, static_cast<int>(std::ceil(px * 1.2)));
    for (Eigen::Index i = 0; i < mesh.V.rows(); ++i) {
        const Eigen::Vector3d p = mesh.V.row(i).transpose();
        int u, v;
        if (!project(p, &u, &v)) continue;
        const double z = (p - centre).dot(toward);
        const double shade = std::clamp(N.row(i).dot(toward), 0.0, 1.0);
        const cv::Vec3b c(static_cast<uchar>(60 + 150 * shade), static_cast<uchar>(70 + 150 * shade),
                          static_cast<uchar>(80 + 160 * shade));
        for (int dv = -splat / 2; dv <= splat / 2; ++dv)
            for (int du = -splat / 2; du <= splat / 2; ++du) {
                const int uu = u + du, vv = v + dv;
                if (uu < 0 || vv < 0 || uu >= box.width || vv >= box.height) continue;
                if (z > depth.at<double>(vv, uu)) {
                    depth.at<double>(vv, uu) = z;
                    view.at<cv::Vec3b>(vv, uu) = c;
                }
            }
    }
    auto flagged = [&](const std::string& n) {
        return std::find(r.flagged.begin(), r.flagged.end(), n) != r.flagged.end();
    };
    for (const BoundMarker& m : r.binding.markers) {
        int u, v;
        if (!project(m.surface, &u, &v)) continue;
        // Behind the surface in this view: drawn hollow.
        const double z = (m.surface - centre).dot(toward);
        const bool hidden = z < depth.at<double>(v, u) - 3;
        cv::circle(view, {u, v}, 5, group_colour(m.group), hidden ? 1 : cv::FILLED, cv::LINE_AA);
        if (flagged(m.name)) cv::circle(view, {u, v}, 9, {0, 0, 255}, 2, cv::LINE_AA);
    }
    for (const Eigen::Vector3d* q : {&r.landmarks.nose_tip, &r.landmarks.mouth, &r.landmarks.eye_l, &r.landmarks.eye_r}) {
        int u, v;
        if (!project(*q, &u, &v)) continue;
        cv::drawMarker(view, {u, v}, {0, 255, 255}, cv::MARKER_CROSS, 14, 2);
    }
    for (const JigMarker& j : r.binding.jig) {
        int u, v;
        if (!project(j.rest, &u, &v)) continue;
        cv::rectangle(view, {u - 5, v - 5}, {u + 5, v + 5}, {20, 20, 20}, cv::FILLED);
        cv::rectangle(view, {u - 5, v - 5}, {u + 5, v + 5}, {255, 255, 255}, 1);
    }
}

}  // namespace

void write_preview(const std::filesystem::path& png, const Mesh& mesh_mm, const BindResult& r) {
    constexpr int kSize = 560;
    cv::Mat img(kSize + 75, 2 * kSize, CV_8UC3, cv::Scalar(40, 40, 40));
    const Eigen::MatrixX3d N = mesh_mm.N.rows() == mesh_mm.V.rows() ? mesh_mm.N : vertex_normals(mesh_mm.V, mesh_mm.F);
    const FaceLandmarks& L = r.landmarks;
    Eigen::Vector3d c = Eigen::Vector3d::Zero();
    for (const BoundMarker& m : r.binding.markers) c += m.surface;
    c /= static_cast<double>(std::max<size_t>(1, r.binding.markers.size()));
    double half = 40;
    for (const BoundMarker& m : r.binding.markers) half = std::max(half, (m.surface - c).norm());
    for (const JigMarker& j : r.binding.jig) half = std::max(half, (j.rest - c).norm());
    half *= 1.25;
    draw_view(img, {0, 40, kSize, kSize}, mesh_mm, N, r, L.lateral * -1.0, L.up, L.forward, c, half);
    draw_view(img, {kSize, 40, kSize, kSize}, mesh_mm, N, r, L.forward, L.up, L.lateral, c, half);
    cv::putText(img, "front", {10, 28}, cv::FONT_HERSHEY_SIMPLEX, 0.7, {230, 230, 230}, 1, cv::LINE_AA);
    cv::putText(img, "side", {kSize + 10, 28}, cv::FONT_HERSHEY_SIMPLEX, 0.7, {230, 230, 230}, 1, cv::LINE_AA);
    char buf[160];
    std::snprintf(buf, sizeof buf, "%zu markers: median %.2f mm, max %.2f mm off the surface; %zu flagged; jig %zu",
                  r.binding.markers.size(), r.median_mm, r.max_mm, r.flagged.size(), r.binding.jig.size());
    cv::putText(img, buf, {10, kSize + 62}, cv::FONT_HERSHEY_SIMPLEX, 0.6, {230, 230, 230}, 1, cv::LINE_AA);
    bool ok = false;
    try {
        ok = cv::imwrite(png.string(), img);
    } catch (const cv::Exception& e) {
        throw IoError(png, std::string("cannot write the preview: ") + e.what());
    }
    if (!ok) throw IoError(png, "cannot write the preview PNG");
}

}  // namespace mofrag::bind
