// sim_rig_snapshot: renders a pose of a face rig to a PNG with a small z-buffer software
// rasteriser (no window system needed), for checking the procedural rig by eye.
//   sim_rig_snapshot OUT.png [--rig procedural|DIR] [--yaw DEG] [--pitch DEG] [--markers]
//                    [SHAPE=WEIGHT ...]
#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <string>

#include "sim/face_rig.h"

using namespace mofrag;

int main(int argc, char** argv) {
    if (argc < 2) {
        std::fprintf(stderr, "usage: sim_rig_snapshot OUT.png [--rig R] [--yaw D] [--pitch D] [--markers] [SHAPE=W ...]\n");
        return 2;
    }
    try {
        std::string out = argv[1], rig_spec = "procedural";
        double yaw = 0, pitch = 0;
        bool markers = false;
        sim::ArkitWeights w;
        for (int i = 2; i < argc; ++i) {
            std::string a = argv[i];
            if (a == "--rig" && i + 1 < argc) rig_spec = argv[++i];
            else if (a == "--yaw" && i + 1 < argc) yaw = std::stod(argv[++i]);
            else if (a == "--pitch" && i + 1 < argc) pitch = std::stod(argv[++i]);
            else if (a == "--markers") markers = true;
            else if (auto eq = a.find('='); eq != std::string::npos) w[a.substr(0, eq)] = std::stod(a.substr(eq + 1));
            else throw std::runtime_error("unknown argument " + a);
        }
        sim::FaceRig rig = sim::rig_from_spec(rig_spec);
        Eigen::MatrixX3d V = sim::posed_vertices(rig, w);
        Positions P = sim::marker_positions(rig, w);
        const Eigen::MatrixX3i& F = rig.neutral.F;
        Eigen::MatrixX3d N = vertex_normals(V, F);

        const int W = 720, H = 860;
        Eigen::Matrix3d R = (Eigen::AngleAxisd(yaw * M_PI / 180, Eigen::Vector3d::UnitY()) *
                             Eigen::AngleAxisd(pitch * M_PI / 180, Eigen::Vector3d::UnitX()))
                                .toRotationMatrix();
        Eigen::Vector3d lo = V.colwise().minCoeff(), hi = V.colwise().maxCoeff();
        Eigen::Vector3d c = 0.5 * (lo + hi);
        if (markers) hi.y() = std::max(hi.y(), P.col(1).maxCoeff());
        const double extent = std::max(hi.x() - lo.x(), hi.y() - lo.y()) * 1.12;
        const double scale = std::min(W, H) / extent;
        auto project = [&](const Eigen::Vector3d& p) {
            Eigen::Vector3d q = R * (p - c);
            return Eigen::Vector3d(W / 2.0 + q.x() * scale, H / 2.0 - q.y() * scale, q.z());
        };
        std::vector<Eigen::Vector3d> S(static_cast<size_t>(V.rows()));
        for (Eigen::Index k = 0; k < V.rows(); ++k) S[static_cast<size_t>(k)] = project(V.row(k).transpose());
        std::vector<double> zbuf(static_cast<size_t>(W * H), -1e30);
        cv::Mat img(H, W, CV_8UC3, cv::Scalar(46, 40, 36));
        const Eigen::Vector3d light = Eigen::Vector3d(-0.35, 0.45, 1.0).normalized();
        for (Eigen::Index f = 0; f < F.rows(); ++f) {
            const Eigen::Vector3d &a = S[static_cast<size_t>(F(f, 0))], &b = S[static_cast<size_t>(F(f, 1))],
                                  &d = S[static_cast<size_t>(F(f, 2))];
            const double area = (b.x() - a.x()) * (d.y() - a.y()) - (b.y() - a.y()) * (d.x() - a.x());
            if (std::abs(area) < 1e-12) continue;
            const bool back = area > 0;  // screen y points down: counter-clockwise faces have area < 0
            int x0 = std::max(0, static_cast<int>(std::floor(std::min({a.x(), b.x(), d.x()}))));
            int x1 = std::min(W - 1, static_cast<int>(std::ceil(std::max({a.x(), b.x(), d.x()}))));
            int y0 = std::max(0, static_cast<int>(std::floor(std::min({a.y(), b.y(), d.y()}))));
            int y1 = std::min(H - 1, static_cast<int>(std::ceil(std::max({a.y(), b.y(), d.y()}))));
            for (int y = y0; y <= y1; ++y)
                for (int x = x0; x <= x1; ++x) {
                    const double px = x + 0.5, py = y + 0.5;
                    double l0 = ((b.x() - px) * (d.y() - py) - (b.y() - py) * (d.x() - px)) / area;
                    double l1 = ((d.x() - px) * (a.y() - py) - (d.y() - py) * (a.x() - px)) / area;
                    double l2 = 1 - l0 - l1;
                    if (l0 < 0 || l1 < 0 || l2 < 0) continue;
                    double z = l0 * a.z() + l1 * b.z() + l2 * d.z();
                    double& zb = zbuf[static_cast<size_t>(y * W + x)];
                    if (z <= zb) continue;
                    zb = z;
                    Eigen::Vector3d n = R * (l0 * N.row(F(f, 0)) + l1 * N.row(F(f, 1)) + l2 * N.row(F(f, 2))).transpose();
                    n.normalize();
                    cv::Vec3b& px3 = img.at<cv::Vec3b>(y, x);
                    if (back) {
                        px3 = cv::Vec3b(30, 25, 70);  // inside of the mouth
                        continue;
                    }
                    double diff = std::max(0.0, n.dot(light));
                    Eigen::Vector3d h = (light + Eigen::Vector3d::UnitZ()).normalized();
                    double spec = std::pow(std::max(0.0, n.dot(h)), 30) * 0.25;
                    double k = 0.18 + 0.82 * diff;
                    px3 = cv::Vec3b(cv::saturate_cast<uchar>(255 * (0.62 * k + spec)),
                                    cv::saturate_cast<uchar>(255 * (0.70 * k + spec)),
                                    cv::saturate_cast<uchar>(255 * (0.86 * k + spec)));
                }
        }
        if (markers)
            for (Eigen::Index i = 0; i < P.rows(); ++i) {
                Eigen::Vector3d s = project(P.row(i).transpose());
                bool jig = rig.layout[static_cast<int>(i)].group == MarkerGroup::Jig;
                cv::circle(img, cv::Point(static_cast<int>(s.x()), static_cast<int>(s.y())), 4,
                           jig ? cv::Scalar(255, 160, 40) : cv::Scalar(40, 220, 60), cv::FILLED, cv::LINE_AA);
            }
        if (!cv::imwrite(out, img)) throw std::runtime_error("cannot write " + out);
        std::printf("%s: %lld vertices, %lld faces\n", out.c_str(), static_cast<long long>(V.rows()),
                    static_cast<long long>(F.rows()));
        return 0;
    } catch (const std::exception& e) {
        std::fprintf(stderr, "sim_rig_snapshot: %s\n", e.what());
        return 1;
    }
}
