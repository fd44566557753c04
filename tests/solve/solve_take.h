#pragma once
// Takes with known blendshape weights for the solver: the ICT FaceKit posed by smooth weight
// curves of expressions (jaw, mouth, brows, cheeks; several shapes together, some one-sided),
// seen through a random marker layout (40–80 skin markers by farthest-point sampling over
// the front of the face, a denser set on the lips, a rigid head band of 4–6 markers 15 mm off
// the forehead in two rows), carried by a rigid head trajectory into a Z-up, millimetre capture space
// about a metre and a half from the origin, with 0.1–0.2 mm of noise. The first frames are
// at rest (the neutral to bind on). Shared by test_solve_accuracy and bench_solve.
#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>
#include <string>
#include <vector>

#include "core/arkit.h"
#include "core/take.h"
#include "solve/rig.h"

namespace mofrag::test {

inline constexpr int kIctFaceArea = 6706;  ///< vertices 0..6705: the ICT face mask
inline constexpr int kRestFrames = 20;     ///< frames at rest at the start of every take

struct SolveCase {
    std::uint64_t seed = 0;
    Take take;                                            ///< capture space, mm
    std::vector<int> vertex;                              ///< true vertex of skin marker i (rows 0..skin-1)
    int skin = 0, lips = 0;                               ///< skin markers (then the band), of them on the lips
    std::vector<Eigen::Vector3d> band_mm;                 ///< head band, mesh space, mm
    std::vector<std::array<float, kArkitShapeCount>> truth;  ///< per frame: the true weights
    std::vector<Eigen::Isometry3d> pose;                  ///< per frame: mesh space (mm) → capture space
    double noise_mm = 0;
};

inline std::vector<int> ict_landmarks(const std::filesystem::path& ict) {
    std::ifstream in(ict / "vertex_indices.json");
    return nlohmann::json::parse(in).at("idx_to_landmark_verts").get<std::vector<int>>();
}

/// Expressions: ARKit shapes with their share of the expression's peak.
inline std::vector<std::vector<std::pair<const char*, float>>> solve_expressions() {
    return {{{"JawOpen", 1.0f}},
            {{"JawOpen", 0.6f}, {"MouthFunnel", 0.8f}},
            {{"MouthSmileLeft", 1.0f}, {"MouthSmileRight", 1.0f}, {"CheekSquintLeft", 0.5f}, {"CheekSquintRight", 0.5f}},
            {{"MouthSmileLeft", 1.0f}},
            {{"MouthPucker", 1.0f}},
            {{"BrowInnerUp", 1.0f}, {"BrowOuterUpLeft", 0.8f}, {"BrowOuterUpRight", 0.8f}},
            {{"BrowDownLeft", 1.0f}, {"BrowDownRight", 1.0f}, {"NoseSneerLeft", 0.5f}, {"NoseSneerRight", 0.5f}},
            {{"MouthFrownLeft", 1.0f}, {"MouthFrownRight", 1.0f}, {"MouthShrugLower", 0.6f}},
            {{"CheekPuff", 1.0f}},
            {{"MouthLeft", 1.0f}},
            {{"MouthStretchLeft", 0.8f}, {"MouthStretchRight", 0.8f}, {"JawOpen", 0.3f}},
            {{"MouthUpperUpLeft", 0.8f}, {"MouthUpperUpRight", 0.8f}},
            {{"MouthLowerDownLeft", 0.7f}, {"MouthLowerDownRight", 0.7f}, {"JawOpen", 0.2f}},
            {{"MouthRight", 1.0f}},
            {{"BrowOuterUpRight", 1.0f}}};
}

/// `count` vertices of `cand` by farthest-point sampling from a random one (appended to `out`,
/// also kept away from what `out` already holds).
inline void farthest_points(const Eigen::MatrixX3d& V, const std::vector<int>& cand, int count, std::mt19937_64& rng,
                            std::vector<int>& out) {
    if (cand.empty()) return;
    std::vector<double> d(cand.size(), 1e300);
    auto relax = [&](int v) {
        for (size_t c = 0; c < cand.size(); ++c) d[c] = std::min(d[c], (V.row(cand[c]) - V.row(v)).norm());
    };
    for (int v : out) relax(v);
    if (out.empty()) {
        const int v = cand[std::uniform_int_distribution<size_t>(0, cand.size() - 1)(rng)];
        out.push_back(v);
        relax(v);
        --count;
    }
    for (int i = 0; i < count; ++i) {
        const size_t c = static_cast<size_t>(std::max_element(d.begin(), d.end()) - d.begin());
        out.push_back(cand[c]);
        relax(cand[c]);
    }
}

/// One case: `rig` = solve::read_rig(ict, 10), `landmarks` = ict_landmarks(ict).
inline SolveCase solve_case(const solve::Rig& rig, const std::vector<int>& landmarks, std::uint64_t seed,
                            int frames = 240, double rate_hz = 60) {
    SolveCase s;
    s.seed = seed;
    std::mt19937_64 rng(seed * 7919 + 13);
    auto U = [&](double a, double b) { return std::uniform_real_distribution<double>(a, b)(rng); };
    auto I = [&](int a, int b) { return std::uniform_int_distribution<int>(a, b)(rng); };
    const Eigen::MatrixX3d& V = rig.neutral.V;  // mm
    const Eigen::MatrixX3d N = vertex_normals(V, rig.neutral.F);
    auto L = [&](int k) -> Eigen::Vector3d { return V.row(landmarks[static_cast<size_t>(k)]).transpose(); };
    // Lips: vertices near the outer lip contour (landmarks 48..59), facing forward.
    std::vector<int> lip_cand, face_cand;
    const double chin_y = L(8).y(), brow_y = std::max(L(19).y(), L(24).y());
    for (int v = 0; v < kIctFaceArea; ++v) {
        const Eigen::Vector3d p = V.row(v).transpose();
        if (N(v, 2) < 0.4 || p.y() < chin_y - 2 || p.y() > brow_y + 35) continue;
        double lip = 1e300, eye = 1e300;
        for (int k = 48; k <= 59; ++k) lip = std::min(lip, (p - L(k)).norm());
        for (int k = 36; k <= 47; ++k) eye = std::min(eye, (p - L(k)).norm());
        if (eye < 11) continue;
        if (lip < 2.5) lip_cand.push_back(v);
        else if (lip > 6 && U(0, 1) < 0.6) face_cand.push_back(v);
    }
    s.lips = I(12, 18);
    const int total = I(40, 80);
    farthest_points(V, lip_cand, s.lips, rng, s.vertex);
    farthest_points(V, face_cand, total - s.lips, rng, s.vertex);
    s.skin = static_cast<int>(s.vertex.size());
    // Head band along the top of the forehead, 15 mm out.
    double top = -1e300;
    for (int v = 0; v < kIctFaceArea; ++v)
        if (std::abs(V(v, 0)) < 10 && N(v, 2) > 0.3) top = std::max(top, V(v, 1));
    const int band = I(4, 6);
    const double spread = U(40, 55);
    for (int j = 0; j < band; ++j) {
        const double x = -spread + 2 * spread * j / (band - 1) + U(-3, 3);
        // Two rows, as a band's markers sit on its upper and lower edge.
        const double y = top - (j % 2 ? 30 : 12) + std::abs(x) * 0.25 + U(-3, 3);
        int best = 0;
        double bd = 1e300;
        for (int v = 0; v < kIctFaceArea; ++v) {
            const double d = std::pow(V(v, 0) - x, 2) + std::pow(V(v, 1) - y, 2) * 4;
            if (N(v, 2) > 0.2 && d < bd) {
                bd = d;
                best = v;
            }
        }
        s.band_mm.push_back(V.row(best).transpose() + 15 * N.row(best).transpose().normalized());
    }
    // Weight curves: expressions one after another (sin² bumps), rest before the first.
    const auto expressions = solve_expressions();
    s.truth.assign(static_cast<size_t>(frames), std::array<float, kArkitShapeCount>{});
    // The brows first (raised, then lowered): skin that never moves would be as rigid as the
    // head band, which is not a face a binding can tell from its band.
    int event = 0;
    for (int t = kRestFrames + I(0, 6); t < frames - 24; ++event) {
        const int pick = event < 2 ? 5 + event : I(0, static_cast<int>(expressions.size()) - 1);
        const auto& e = expressions[static_cast<size_t>(pick)];
        const int len = I(24, 48);
        const double peak = event < 2 ? U(0.7, 0.95) : U(0.35, 0.95);
        for (int k = t; k <= std::min(t + len, frames - 1); ++k) {
            const double a = std::sin(M_PI * (k - t) / len);
            for (const auto& [name, share] : e)
                s.truth[static_cast<size_t>(k)][static_cast<size_t>(*arkit_shape_index(name))] =
                    static_cast<float>(peak * share * a * a);
        }
        t += len + I(2, 12);
    }
    // Head trajectory and the capture.
    const double az = U(-M_PI, M_PI), face_dir = U(-M_PI, M_PI);
    const Eigen::Vector3d base(1000 * std::cos(az), 1000 * std::sin(az), U(1350, 1650));
    const double ph[5] = {U(0, 6.3), U(0, 6.3), U(0, 6.3), U(0, 6.3), U(0, 6.3)};
    s.noise_mm = U(0.1, 0.2);
    std::normal_distribution<double> noise(0, s.noise_mm);
    std::vector<MarkerInfo> info;
    for (int i = 0; i < s.skin; ++i) {
        char buf[16];
        std::snprintf(buf, sizeof buf, "F%02d", i + 1);
        info.push_back({buf, MarkerGroup::Other, std::nullopt});
    }
    for (int j = 0; j < band; ++j) info.push_back({"HB" + std::to_string(j + 1), MarkerGroup::Other, std::nullopt});
    s.take.layout = MarkerLayout(info);
    s.take.rate_hz = rate_hz;
    s.take.first_frame = 1;
    for (int k = 0; k < frames; ++k) {
        const double t = k / rate_hz;
        Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
        T.translate(base + Eigen::Vector3d(25 * std::sin(0.9 * t + ph[0]), 15 * std::sin(0.6 * t + ph[1]),
                                           8 * std::sin(1.3 * t + ph[2])));
        T.rotate(Eigen::AngleAxisd(face_dir, Eigen::Vector3d::UnitZ()));
        T.rotate(Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitX()));  // Y-up mesh → Z-up capture
        T.rotate(Eigen::AngleAxisd(0.25 * std::sin(0.8 * t + ph[3]), Eigen::Vector3d::UnitY()));
        T.rotate(Eigen::AngleAxisd(0.12 * std::sin(1.1 * t + ph[4]), Eigen::Vector3d::UnitX()));
        T.rotate(Eigen::AngleAxisd(0.08 * std::sin(0.7 * t), Eigen::Vector3d::UnitZ()));
        const auto& w = s.truth[static_cast<size_t>(k)];
        MarkerFrame f(s.take.layout.size());
        f.index = s.take.first_frame + k;
        f.source_time_s = f.receive_time_s = t;
        for (int i = 0; i < s.skin; ++i) {
            const int v = s.vertex[static_cast<size_t>(i)];
            Eigen::Vector3d p = V.row(v).transpose();
            for (int sh = 0; sh < kArkitShapeCount; ++sh)
                if (w[static_cast<size_t>(sh)] != 0 && rig.has(sh))
                    p += static_cast<double>(w[static_cast<size_t>(sh)]) *
                         rig.delta[static_cast<size_t>(sh)].row(v).transpose();
            f.set(i, T * p + Eigen::Vector3d(noise(rng), noise(rng), noise(rng)));
        }
        for (int j = 0; j < band; ++j)
            f.set(s.skin + j, T * s.band_mm[static_cast<size_t>(j)] + Eigen::Vector3d(noise(rng), noise(rng), noise(rng)));
        s.take.frames.push_back(std::move(f));
        s.pose.push_back(T);
    }
    return s;
}

}  // namespace mofrag::test
