#pragma once
// ICT FaceKit set-up shared by the deform benchmarks: the neutral mesh in mm, a deterministic
// 64-marker optical layout on the face area, and ground-truth expressions from the ARKit shapes.
#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <random>
#include <string>
#include <vector>

#include "core/marker_frame.h"
#include "core/marker_layout.h"
#include "core/mesh.h"
#include <cstdio>
#include <stdexcept>

namespace mofrag::bench {

inline std::filesystem::path ict_dir() {
    const char* env = std::getenv("MOFRAG_SHARED_DATA");
    return std::filesystem::path(env ? env : MOFRAG_DEFAULT_SHARED_DATA) / "meshes" / "ict-facekit";
}

constexpr int kNarrowFace = 6706;  ///< vertices 0..6705: the face mask (ICT README)

struct IctFace {
    Mesh mesh;                      ///< neutral, mm
    std::vector<int> landmarks;     ///< 68 Multi-PIE landmark vertices
    MarkerLayout layout;            ///< markers with .vertex set
    Positions rest;                 ///< marker positions on the neutral, mm
    std::vector<int> lip_region;    ///< face vertices within 8 mm of the lip contours
    double min_marker_spacing = 0, min_spacing_off_lips = 0;
};

// Minimal OBJ reading (v and f lines, polygons fanned) for the benchmark only: replay::read_obj
// in this tree currently rejects the ICT files.
inline Mesh read_obj_simple(const std::filesystem::path& path) {
    std::ifstream in(path);
    if (!in) throw std::runtime_error("cannot open " + path.string());
    std::vector<double> v;
    std::vector<int> f;
    std::string line;
    while (std::getline(in, line)) {
        if (line.size() > 2 && line[0] == 'v' && line[1] == ' ') {
            double x, y, z;
            if (std::sscanf(line.c_str() + 2, "%lf %lf %lf", &x, &y, &z) == 3) v.insert(v.end(), {x, y, z});
        } else if (line.size() > 2 && line[0] == 'f' && line[1] == ' ') {
            std::vector<int> poly;
            const char* p = line.c_str() + 2;
            while (*p) {
                while (*p == ' ' || *p == '\t') ++p;
                if (!*p || *p == '\r') break;
                poly.push_back(std::atoi(p) - 1);
                while (*p && *p != ' ' && *p != '\t') ++p;
            }
            for (size_t k = 2; k < poly.size(); ++k) f.insert(f.end(), {poly[0], poly[k - 1], poly[k]});
        }
    }
    Mesh m;
    m.V = Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>>(v.data(), static_cast<Eigen::Index>(v.size() / 3), 3);
    m.F = Eigen::Map<Eigen::Matrix<int, Eigen::Dynamic, 3, Eigen::RowMajor>>(f.data(), static_cast<Eigen::Index>(f.size() / 3), 3);
    return m;
}

inline Mesh read_ict(const std::string& name) {
    Mesh m = read_obj_simple(ict_dir() / (name + ".obj"));
    m.V *= 10.0;  // ICT is in centimetres
    m.N.resize(0, 3);
    return m;
}

inline IctFace ict_face() {
    IctFace f;
    f.mesh = read_ict("generic_neutral_mesh");
    std::ifstream in(ict_dir() / "vertex_indices.json");
    const auto j = nlohmann::json::parse(in);
    f.landmarks = j.at("idx_to_landmark_verts").get<std::vector<int>>();
    const Eigen::MatrixX3d& V = f.mesh.V;
    const Eigen::MatrixX3d N = vertex_normals(V, f.mesh.F);
    auto L = [&](int k) -> Eigen::Vector3d { return V.row(f.landmarks[static_cast<size_t>(k)]).transpose(); };
    auto nearest = [&](const Eigen::Vector3d& p) {
        Eigen::Index best = 0;
        (V.topRows(kNarrowFace).rowwise() - p.transpose()).rowwise().squaredNorm().minCoeff(&best);
        return static_cast<int>(best);
    };
    auto polyline_point = [&](const std::vector<int>& ids, double s) {
        std::vector<double> acc{0};
        for (size_t k = 1; k < ids.size(); ++k) acc.push_back(acc.back() + (L(ids[k]) - L(ids[k - 1])).norm());
        const double target = s * acc.back();
        for (size_t k = 1; k < ids.size(); ++k)
            if (target <= acc[k] || k + 1 == ids.size()) {
                const double t = (target - acc[k - 1]) / std::max(acc[k] - acc[k - 1], 1e-12);
                return Eigen::Vector3d((1 - t) * L(ids[k - 1]) + t * L(ids[k]));
            }
        return L(ids.back());
    };
    std::vector<MarkerInfo> info;
    std::vector<int> verts;
    auto add = [&](const std::string& name, MarkerGroup g, int v) {
        info.push_back({name, g, v});
        verts.push_back(v);
    };
    // Lips: 8 markers per lip on the mid-vermilion line (halfway between the outer and inner
    // contour landmarks), corners on the outer contour's ends.
    const std::vector<int> upper_outer{48, 49, 50, 51, 52, 53, 54}, upper_inner{48, 60, 61, 62, 63, 64, 54};
    const std::vector<int> lower_outer{48, 59, 58, 57, 56, 55, 54}, lower_inner{48, 67, 66, 65, 64, 54};
    for (int k = 0; k < 8; ++k) {
        const double s = 0.14 + 0.72 * k / 7.0;  // clear of the corners, where the lips converge
        add("lip_up_" + std::to_string(k), MarkerGroup::LipUpper,
            nearest(0.5 * (polyline_point(upper_outer, s) + polyline_point(upper_inner, s))));
        add("lip_lo_" + std::to_string(k), MarkerGroup::LipLower,
            nearest(0.5 * (polyline_point(lower_outer, s) + polyline_point(lower_inner, s))));
    }
    add("mouth_corner_r", MarkerGroup::Other, f.landmarks[48]);
    add("mouth_corner_l", MarkerGroup::Other, f.landmarks[54]);
    // Candidates for the rest: front-facing face-mask vertices, away from the eyes, between the
    // chin and a forehead band above the brows.
    double brow_y = -1e9;
    for (int k = 17; k <= 26; ++k) brow_y = std::max(brow_y, L(k).y());
    const double chin_y = L(8).y();
    std::vector<int> cand;
    for (int v = 0; v < kNarrowFace; ++v) {
        const Eigen::Vector3d p = V.row(v).transpose();
        if (N(v, 2) < 0.35 || p.y() < chin_y - 4 || p.y() > brow_y + 38) continue;
        bool near_eye = false;
        for (int k = 36; k <= 47; ++k) near_eye |= (p - L(k)).norm() < 9;
        if (near_eye) continue;
        cand.push_back(v);
    }
    // Farthest-point sampling from the lip markers, deterministic.
    std::vector<double> d(cand.size(), 1e300);
    auto relax = [&](int v) {
        for (size_t c = 0; c < cand.size(); ++c) d[c] = std::min(d[c], (V.row(cand[c]) - V.row(v)).norm());
    };
    for (int v : verts) relax(v);
    const double nose_y = L(30).y(), mouth_y = L(51).y(), lower_lip_y = L(57).y();
    int count = 0;
    while (static_cast<int>(verts.size()) < 64) {
        const size_t c = static_cast<size_t>(std::max_element(d.begin(), d.end()) - d.begin());
        const int v = cand[c];
        const Eigen::Vector3d p = V.row(v).transpose();
        MarkerGroup g = MarkerGroup::Cheek;
        if (p.y() > brow_y + 10) g = MarkerGroup::Forehead;
        else if (p.y() > brow_y - 10 && std::abs(p.x()) > 8) g = MarkerGroup::Brow;
        else if (std::abs(p.x()) < 18 && p.y() > nose_y - 8 && p.y() < brow_y - 5) g = MarkerGroup::Nose;
        else if (p.y() < lower_lip_y - 4) g = std::abs(p.x()) < 30 ? MarkerGroup::Chin : MarkerGroup::Jaw;
        else if (p.y() < mouth_y + 12 && std::abs(p.x()) < 30) g = MarkerGroup::Other;  // around the mouth
        std::string name = std::to_string(count++);
        name.insert(name.begin(), 'm');  // (GCC 12 warns falsely about "m" + std::string)
        add(name, g, v);
        relax(v);
    }
    f.layout = MarkerLayout(info);
    f.rest.resize(static_cast<Eigen::Index>(verts.size()), 3);
    for (size_t k = 0; k < verts.size(); ++k) f.rest.row(static_cast<Eigen::Index>(k)) = V.row(verts[k]);
    f.min_marker_spacing = f.min_spacing_off_lips = 1e300;
    for (size_t a = 0; a < verts.size(); ++a)
        for (size_t b = a + 1; b < verts.size(); ++b) {
            const double dd = (V.row(verts[a]) - V.row(verts[b])).norm();
            f.min_marker_spacing = std::min(f.min_marker_spacing, dd);
            if (a >= 18 && b >= 18) f.min_spacing_off_lips = std::min(f.min_spacing_off_lips, dd);
        }
    // Lip region for the report.
    std::vector<Eigen::Vector3d> contour;
    for (const auto* ids : {&upper_outer, &upper_inner, &lower_outer, &lower_inner})
        for (int s = 0; s <= 40; ++s) contour.push_back(polyline_point(*ids, s / 40.0));
    for (int v = 0; v < kNarrowFace; ++v) {
        double m = 1e300;
        for (const auto& c : contour) m = std::min(m, (V.row(v).transpose() - c).norm());
        if (m < 8) f.lip_region.push_back(v);
    }
    return f;
}

/// One ground-truth expression: ARKit shape weights.
using Expression = std::vector<std::pair<std::string, double>>;

inline std::vector<std::pair<std::string, Expression>> ict_expressions() {
    std::vector<std::pair<std::string, Expression>> e = {
        {"jaw_open", {{"jawOpen", 0.7}}},
        {"smile", {{"mouthSmile_L", 0.8}, {"mouthSmile_R", 0.8}}},
        {"pucker", {{"mouthPucker", 0.9}}},
        {"funnel", {{"mouthFunnel", 0.8}, {"jawOpen", 0.2}}},
        {"mouth_left", {{"mouthLeft", 0.7}}},
        {"lip_roll", {{"mouthRollLower", 0.6}, {"mouthRollUpper", 0.4}}},
        {"stretch", {{"mouthStretch_L", 0.6}, {"mouthStretch_R", 0.6}, {"jawOpen", 0.3}}},
        {"frown", {{"mouthFrown_L", 0.8}, {"mouthFrown_R", 0.8}}},
        {"upper_up_lower_down", {{"mouthUpperUp_L", 0.7}, {"mouthUpperUp_R", 0.7}, {"mouthLowerDown_L", 0.7}, {"mouthLowerDown_R", 0.7}}},
        {"cheek_puff", {{"cheekPuff_L", 0.8}, {"cheekPuff_R", 0.8}}},
        {"cheek_squint_smile", {{"cheekSquint_L", 0.8}, {"cheekSquint_R", 0.8}, {"mouthSmile_L", 0.5}, {"mouthSmile_R", 0.5}}},
        {"brows_up", {{"browInnerUp_L", 0.9}, {"browInnerUp_R", 0.9}, {"browOuterUp_L", 0.6}, {"browOuterUp_R", 0.6}}},
        {"brows_down_sneer", {{"browDown_L", 0.8}, {"browDown_R", 0.8}, {"noseSneer_L", 0.5}, {"noseSneer_R", 0.5}}},
        {"jaw_left_press", {{"jawLeft", 0.6}, {"mouthPress_L", 0.5}, {"mouthPress_R", 0.5}}},
        {"jaw_forward_shrug", {{"jawForward", 0.5}, {"mouthShrugLower", 0.6}}},
        {"jaw_open_close", {{"jawOpen", 0.5}, {"mouthClose", 0.3}}},
    };
    const std::vector<std::string> pool = {"jawOpen", "mouthSmile_L", "mouthSmile_R", "mouthPucker", "mouthFunnel",
                                           "mouthLeft", "mouthRight", "mouthFrown_L", "mouthFrown_R",
                                           "mouthUpperUp_L", "mouthUpperUp_R", "mouthLowerDown_L", "mouthLowerDown_R",
                                           "cheekPuff_L", "cheekPuff_R", "cheekSquint_L", "cheekSquint_R",
                                           "browInnerUp_L", "browInnerUp_R", "browDown_L", "browDown_R",
                                           "mouthStretch_L", "mouthStretch_R", "mouthRollLower", "jawLeft"};
    std::mt19937 rng(2024);
    std::uniform_real_distribution<double> w(0.1, 0.6);
    std::uniform_int_distribution<size_t> pick(0, pool.size() - 1);
    for (int k = 0; k < 8; ++k) {
        Expression x;
        for (int s = 0; s < 4; ++s) x.push_back({pool[pick(rng)], w(rng)});
        e.push_back({"mix_" + std::to_string(k), x});
    }
    return e;
}

}  // namespace mofrag::bench
