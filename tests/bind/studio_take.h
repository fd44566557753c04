#pragma once
// A "studio take" with ground truth, built from the ICT FaceKit (cm, Y-up): markers on known
// face vertices moved by ARKit expression shapes over 300 frames, a rigid head band 15 mm off
// the forehead, all in a Z-up, millimetre world frame about a metre from the origin with a
// head motion (rotation + translation). The markers are named as a studio might name them,
// and carry no groups.
#include <Eigen/Geometry>
#include <cmath>
#include <filesystem>
#include <map>
#include <random>
#include <string>
#include <vector>

#include "core/take.h"
#include "replay/obj.h"

namespace mofrag::test {

inline constexpr int kIctNarrowFace = 6706;  ///< vertices 0..6705: the ICT face mask

struct StudioTake {
    Take take;                                 ///< capture space, mm
    Mesh neutral_cm;                           ///< the ICT neutral as shipped (cm)
    std::vector<int> vertex;                   ///< true vertex of each skin marker (take rows 0..#skin-1)
    int skin = 0;                              ///< skin markers come first, then the head band
    std::vector<Eigen::Vector3d> band_mesh_mm; ///< head-band markers in the mesh's frame, mm
    std::vector<Eigen::MatrixX3d> truth_mm;    ///< per frame: the true expression mesh, mm, mesh frame
    std::vector<Eigen::Isometry3d> pose;       ///< per frame: mesh frame (mm) → capture space
};

/// Shapes and their weight curves: smooth bumps with neutral stretches between (about half
/// of the take is neutral).
inline std::vector<std::pair<std::string, std::vector<std::pair<int, double>>>> studio_script() {
    // {shape, {(start frame, peak weight), …}}: each bump lasts 24 frames.
    return {{"jawOpen", {{20, 0.6}, {150, 0.35}}},
            {"mouthSmile_L", {{50, 0.7}}},
            {"mouthSmile_R", {{50, 0.7}}},
            {"mouthPucker", {{80, 0.8}}},
            {"browInnerUp_L", {{110, 0.8}}},
            {"browInnerUp_R", {{110, 0.8}}},
            {"mouthFunnel", {{150, 0.6}}},
            {"cheekPuff_L", {{190, 0.7}}},
            {"cheekPuff_R", {{190, 0.7}}},
            {"mouthLeft", {{230, 0.6}}},
            {"mouthFrown_L", {{265, 0.6}}},
            {"mouthFrown_R", {{265, 0.6}}}};
}

inline double bump(int k, int start, double peak) {
    constexpr int kLen = 24;
    if (k < start || k > start + kLen) return 0;
    const double s = std::sin(M_PI * (k - start) / kLen);
    return peak * s * s;
}

/// Mesh frame (mm, Y-up) → capture space at frame k: Z-up, about 1.3 m out, a nod, a turn,
/// a tilt and a sway.
inline Eigen::Isometry3d studio_pose(int k, double rate_hz) {
    const double t = k / rate_hz;
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.translate(Eigen::Vector3d(850, -620, 1450) + Eigen::Vector3d(25 * std::sin(0.9 * t), 15 * std::sin(0.6 * t + 1), 8 * std::sin(1.3 * t)));
    T.rotate(Eigen::AngleAxisd(0.7, Eigen::Vector3d::UnitZ()));       // facing somewhere
    T.rotate(Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitX()));  // Y-up → Z-up
    T.rotate(Eigen::AngleAxisd(0.25 * std::sin(0.8 * t), Eigen::Vector3d::UnitY()));     // turn
    T.rotate(Eigen::AngleAxisd(0.12 * std::sin(1.1 * t + 0.5), Eigen::Vector3d::UnitX()));  // nod
    T.rotate(Eigen::AngleAxisd(0.08 * std::sin(0.7 * t + 2), Eigen::Vector3d::UnitZ()));    // tilt
    return T;
}

/// The skin marker vertices: 46 face-mask vertices picked by farthest-point sampling (from the
/// nose tip, over front-facing vertices between the chin and the forehead, away from the eye
/// openings), plus the 6 outer lip-contour landmarks 49, 51, 53, 55, 57, 59.
inline std::vector<int> studio_vertices(const Mesh& mm, const std::vector<int>& landmarks) {
    const Eigen::MatrixX3d& V = mm.V;
    const Eigen::MatrixX3d N = vertex_normals(V, mm.F);
    auto L = [&](int k) -> Eigen::Vector3d { return V.row(landmarks[static_cast<size_t>(k)]).transpose(); };
    std::vector<int> out;
    for (int k : {50, 52, 56, 58, 48, 54}) out.push_back(landmarks[static_cast<size_t>(k)]);
    const double chin_y = L(8).y(), brow_y = std::max(L(19).y(), L(24).y());
    std::vector<int> cand;
    for (int v = 0; v < kIctNarrowFace; ++v) {
        const Eigen::Vector3d p = V.row(v).transpose();
        if (N(v, 2) < 0.4 || p.y() < chin_y - 2 || p.y() > brow_y + 35) continue;
        bool near_eye = false;
        for (int k = 36; k <= 47; ++k) near_eye |= (p - L(k)).norm() < 11;
        bool near_lips = false;
        for (int k = 48; k <= 67; ++k) near_lips |= (p - L(k)).norm() < 6;
        if (near_eye || near_lips) continue;
        cand.push_back(v);
    }
    std::vector<double> d(cand.size(), 1e300);
    auto relax = [&](int v) {
        for (size_t c = 0; c < cand.size(); ++c) d[c] = std::min(d[c], (V.row(cand[c]) - V.row(v)).norm());
    };
    for (int v : out) relax(v);
    relax(landmarks[30]);
    out.push_back(landmarks[30]);
    while (out.size() < 52) {
        const size_t c = static_cast<size_t>(std::max_element(d.begin(), d.end()) - d.begin());
        out.push_back(cand[c]);
        relax(cand[c]);
    }
    return out;
}

/// The studio take; `noise_mm`: per-coordinate Gaussian noise of the capture.
inline StudioTake studio_take(const std::filesystem::path& ict, const std::vector<int>& landmarks,
                              double noise_mm = 0.1, int frames = 300, double rate_hz = 60) {
    StudioTake s;
    s.neutral_cm = replay::read_obj(ict / "generic_neutral_mesh.obj");
    Mesh mm = s.neutral_cm;
    mm.V *= 10;
    s.vertex = studio_vertices(mm, landmarks);
    s.skin = static_cast<int>(s.vertex.size());
    // Head band: 5 markers 15 mm out from the forehead's top row (along the normal).
    const Eigen::MatrixX3d N = vertex_normals(mm.V, mm.F);
    double top = -1e300;
    for (int v = 0; v < kIctNarrowFace; ++v)
        if (std::abs(mm.V(v, 0)) < 10 && N(v, 2) > 0.3) top = std::max(top, mm.V(v, 1));
    for (double x : {-50.0, -25.0, 0.0, 25.0, 50.0}) {
        int best = 0;
        double bd = 1e300;
        for (int v = 0; v < kIctNarrowFace; ++v) {
            const double d = std::pow(mm.V(v, 0) - x, 2) + std::pow(mm.V(v, 1) - (top - 12 + std::abs(x) * 0.25), 2) * 4;
            if (N(v, 2) > 0.2 && d < bd) {
                bd = d;
                best = v;
            }
        }
        s.band_mesh_mm.push_back(mm.V.row(best).transpose() + 15 * N.row(best).transpose().normalized());
    }
    // Expression shapes (deltas in mm).
    std::map<std::string, Eigen::MatrixX3d> delta;
    for (const auto& [name, bumps] : studio_script()) {
        (void)bumps;
        delta[name] = replay::read_obj(ict / (name + ".obj")).V * 10 - mm.V;
    }
    std::vector<MarkerInfo> info;
    for (int i = 0; i < s.skin; ++i) {
        char buf[16];
        std::snprintf(buf, sizeof buf, "FACE_%02d", i + 1);
        info.push_back({buf, MarkerGroup::Other, std::nullopt});
    }
    for (size_t j = 0; j < s.band_mesh_mm.size(); ++j) info.push_back({"HB" + std::to_string(j + 1), MarkerGroup::Other, std::nullopt});
    s.take.layout = MarkerLayout(info);
    s.take.rate_hz = rate_hz;
    s.take.first_frame = 1;
    std::mt19937 rng(7);
    std::normal_distribution<double> noise(0, noise_mm);
    for (int k = 0; k < frames; ++k) {
        Eigen::MatrixX3d V = mm.V;
        for (const auto& [name, bumps] : studio_script())
            for (const auto& [start, peak] : bumps)
                if (const double w = bump(k, start, peak); w > 0) V += w * delta[name];
        const Eigen::Isometry3d T = studio_pose(k, rate_hz);
        MarkerFrame f(s.take.layout.size());
        f.index = s.take.first_frame + k;
        f.source_time_s = k / rate_hz;
        f.receive_time_s = f.source_time_s;
        auto put = [&](int row, const Eigen::Vector3d& p) {
            f.set(row, T * p + Eigen::Vector3d(noise(rng), noise(rng), noise(rng)));
        };
        for (int i = 0; i < s.skin; ++i) put(i, V.row(s.vertex[static_cast<size_t>(i)]).transpose());
        for (size_t j = 0; j < s.band_mesh_mm.size(); ++j) put(s.skin + static_cast<int>(j), s.band_mesh_mm[j]);
        s.take.frames.push_back(std::move(f));
        s.truth_mm.push_back(V.topRows(kIctNarrowFace));
        s.pose.push_back(T);
    }
    return s;
}

}  // namespace mofrag::test
