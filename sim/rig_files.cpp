// Face rigs from folders of OBJ files (ICT FaceKit style) and from a layout file.
#include <algorithm>
#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>

#include "core/error.h"
#include "replay/json_file.h"
#include "replay/layout_json.h"
#include "replay/obj.h"
#include "sim/face_rig.h"

namespace mofrag::sim {

namespace fs = std::filesystem;

// ---------------------------------------------------------------------------------------
// Rigs from files.

namespace {

fs::path find_neutral(const fs::path& dir, const std::vector<fs::path>& objs) {
    for (const char* name : {"generic_neutral_mesh.obj", "neutral.obj", "Neutral.obj"})
        if (fs::exists(dir / name)) return dir / name;
    std::vector<fs::path> cand;
    for (const auto& p : objs) {
        std::string s = p.stem().string();
        std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
        if (s.find("neutral") != std::string::npos) cand.push_back(p);
    }
    if (cand.size() == 1) return cand[0];
    throw IoError(dir, cand.empty() ? "no neutral mesh (generic_neutral_mesh.obj, neutral.obj or *neutral*.obj)"
                                    : "several OBJs could be the neutral mesh; name one neutral.obj");
}

std::optional<FaceFrame> frame_from_landmarks(const fs::path& json_path, const Eigen::MatrixX3d& V) {
    if (!fs::exists(json_path)) return std::nullopt;
    const nlohmann::json j = replay::read_json_file(json_path);
    if (!j.contains("idx_to_landmark_verts")) return std::nullopt;
    std::vector<int> lm;
    try {
        lm = j["idx_to_landmark_verts"].get<std::vector<int>>();
    } catch (const std::exception&) {
        throw FormatError(json_path, "idx_to_landmark_verts is not a list of vertex indices");
    }
    if (lm.size() < 68) throw FormatError(json_path, "idx_to_landmark_verts has " + std::to_string(lm.size()) + " entries, expected 68");
    for (int v : lm)
        if (v < 0 || v >= V.rows())
            throw FormatError(json_path, "landmark vertex " + std::to_string(v) + " is outside the mesh (" +
                                             std::to_string(V.rows()) + " vertices)");
    auto P = [&](int i) { return Eigen::Vector3d(V.row(lm[static_cast<size_t>(i)]).transpose()); };
    auto mean = [&](int a, int b) {
        Eigen::Vector3d s = Eigen::Vector3d::Zero();
        for (int i = a; i <= b; ++i) s += P(i);
        return Eigen::Vector3d(s / (b - a + 1));
    };
    FaceFrame f;
    Eigen::Vector3d c1 = P(48), c2 = P(54), e1 = mean(36, 41), e2 = mean(42, 47);
    f.mouth_left = c1.x() > c2.x() ? c1 : c2;
    f.mouth_right = c1.x() > c2.x() ? c2 : c1;
    f.eye_left = e1.x() > e2.x() ? e1 : e2;
    f.eye_right = e1.x() > e2.x() ? e2 : e1;
    f.nose_tip = P(30);
    f.chin = P(8);
    return f;
}

FaceFrame frame_from_shapes(const FaceRig& rig) {
    auto need = [&](const std::string& n) {
        auto k = rig.shape_index(n);
        if (!k)
            throw Error("rig " + rig.name + ": cannot place markers automatically without a '" + n +
                        "' shape or vertex_indices.json landmarks; give a layout file");
        return rig.shape_deltas[static_cast<size_t>(*k)];
    };
    const Eigen::MatrixX3d& V = rig.neutral.V;
    auto argmax = [&](const Eigen::MatrixX3d& D) {
        Eigen::Index best = 0;
        D.rowwise().squaredNorm().maxCoeff(&best);
        return Eigen::Vector3d(V.row(best).transpose());
    };
    FaceFrame f;
    f.mouth_left = argmax(need("mouthSmile_L"));
    f.mouth_right = argmax(need("mouthSmile_R"));
    if (f.mouth_left.x() < f.mouth_right.x()) std::swap(f.mouth_left, f.mouth_right);
    const Eigen::MatrixX3d& jaw = need("jawOpen");
    const double my = 0.5 * (f.mouth_left.y() + f.mouth_right.y());
    const double half = 0.5 * (f.mouth_left.x() - f.mouth_right.x());
    Eigen::Index nose = -1, chin = -1;
    const double jmax = jaw.rowwise().norm().maxCoeff();
    for (Eigen::Index k = 0; k < V.rows(); ++k) {
        if (std::abs(V(k, 0)) > 0.3 * half) continue;
        if (V(k, 1) > my && V(k, 1) < my + 3 * half && (nose < 0 || V(k, 2) > V(nose, 2))) nose = k;
        if (jaw.row(k).norm() > 0.7 * jmax && V(k, 1) < my && (chin < 0 || V(k, 1) < V(chin, 1)) &&
            V(k, 2) > 0.5 * (f.mouth_left.z() + f.mouth_right.z()) - half)
            chin = k;
    }
    if (nose < 0 || chin < 0) throw Error("rig " + rig.name + ": cannot find nose and chin; give a layout file");
    f.nose_tip = V.row(nose).transpose();
    f.chin = V.row(chin).transpose();
    const double ey = f.nose_tip.y() + 1.1 * (f.nose_tip.y() - my);
    f.eye_left = Eigen::Vector3d(1.28 * half, ey, f.nose_tip.z());
    f.eye_right = Eigen::Vector3d(-1.28 * half, ey, f.nose_tip.z());
    return f;
}

void add_jig_above(MarkerLayout face, const Eigen::MatrixX3d& V, FaceRig& rig) {
    // The jig of a hand-made layout: the standard jig shape scaled to the face markers' height
    // and set above the highest of them.
    Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e300), hi = -lo, top = Eigen::Vector3d::Zero();
    for (const auto& m : face.markers()) {
        Eigen::Vector3d p = V.row(*m.vertex).transpose();
        if (p.y() > hi.y()) top = p;
        lo = lo.cwiseMin(p);
        hi = hi.cwiseMax(p);
    }
    const double s = std::max(1e-6, (hi.y() - lo.y()) / 180.0);  // procedural face markers span 180 mm
    rig.jig_rest = jig_template(0.5 * (lo.x() + hi.x()), top.y() - 100 * s, top.z() - 63 * s, s);
    for (int k = 0; k < rig.jig_rest.rows(); ++k) face.add({jig_name(k), MarkerGroup::Jig, std::nullopt});
    rig.layout = std::move(face);
}

}  // namespace

FaceRig load_rig(const fs::path& dir, const std::optional<fs::path>& layout_path) {
    if (!fs::is_directory(dir)) throw IoError(dir, "not a folder (a rig is a folder of OBJ files)");
    std::vector<fs::path> objs;
    for (const auto& e : fs::directory_iterator(dir))
        if (e.is_regular_file() && e.path().extension() == ".obj") objs.push_back(e.path());
    std::sort(objs.begin(), objs.end());
    const fs::path neutral_path = find_neutral(dir, objs);

    FaceRig rig;
    rig.name = dir.string();
    rig.neutral = replay::read_obj(neutral_path);
    if (std::string why = mesh_problem(rig.neutral); !why.empty()) throw FormatError(neutral_path, why);
    const double height = rig.neutral.V.col(1).maxCoeff() - rig.neutral.V.col(1).minCoeff();
    const double scale = height < 60 ? 10.0 : 1.0;  // centimetre meshes (ICT FaceKit) to mm
    rig.neutral.V *= scale;

    for (const auto& p : objs) {
        if (p == neutral_path) continue;
        Mesh m = replay::read_obj(p);
        if (m.V.rows() != rig.neutral.V.rows())
            throw FormatError(p, "topology differs from " + neutral_path.filename().string() + ": " +
                                     std::to_string(m.V.rows()) + " vertices, neutral has " +
                                     std::to_string(rig.neutral.V.rows()));
        if (m.F.rows() != rig.neutral.F.rows() || m.F != rig.neutral.F)
            throw FormatError(p, "topology differs from " + neutral_path.filename().string() +
                                     ": face list is not the same (" + std::to_string(m.F.rows()) + " vs " +
                                     std::to_string(rig.neutral.F.rows()) + " faces)");
        rig.shape_names.push_back(p.stem().string());
        rig.shape_deltas.push_back(m.V * scale - rig.neutral.V);
    }
    if (rig.shape_names.empty()) throw IoError(dir, "no expression shapes beside the neutral mesh");
    rig.neutral.N = vertex_normals(rig.neutral.V, rig.neutral.F);

    if (layout_path) {
        MarkerLayout read = replay::read_layout_json(*layout_path);
        std::vector<Eigen::RowVector3d> jig;
        for (int i = 0; i < read.size(); ++i) {
            const MarkerInfo& m = read[i];
            if (m.group == MarkerGroup::Jig && !m.vertex) continue;
            if (!m.vertex)
                throw FormatError(*layout_path, "marker " + m.name + " is not bound to a vertex");
            if (*m.vertex < 0 || *m.vertex >= rig.neutral.V.rows())
                throw FormatError(*layout_path, "marker " + m.name + " is bound to vertex " +
                                                    std::to_string(*m.vertex) + ", the mesh has " +
                                                    std::to_string(rig.neutral.V.rows()));
        }
        // Face markers from the file; the jig (if the file has none with positions) is placed.
        MarkerLayout face;
        for (const auto& m : read.markers())
            if (m.vertex) face.add(m);
        face.triangles = read.triangles;
        if (face.empty()) throw FormatError(*layout_path, "no markers bound to vertices");
        add_jig_above(face, rig.neutral.V, rig);
        return rig;
    }

    Eigen::VectorXd lower_jaw;
    if (auto k = rig.shape_index("jawOpen")) {
        Eigen::VectorXd mag = rig.shape_deltas[static_cast<size_t>(*k)].rowwise().norm();
        const double mx = mag.maxCoeff();
        if (mx > 0) lower_jaw = mag / mx;
    }
    auto lm = frame_from_landmarks(dir / "vertex_indices.json", rig.neutral.V);
    const FaceFrame frame = lm ? *lm : frame_from_shapes(rig);
    rig.layout = place_layout(rig.neutral, frame, lower_jaw, &rig.jig_rest);
    return rig;
}

FaceRig rig_from_spec(const std::string& spec, const std::optional<fs::path>& layout) {
    if (spec.empty() || spec == "procedural") {
        if (layout) {
            FaceRig rig = procedural_rig();
            MarkerLayout read = replay::read_layout_json(*layout);
            MarkerLayout face;
            for (const auto& m : read.markers()) {
                if (!m.vertex) continue;
                if (*m.vertex < 0 || *m.vertex >= rig.neutral.V.rows())
                    throw FormatError(*layout, "marker " + m.name + " is bound to vertex " +
                                                   std::to_string(*m.vertex) + ", the mesh has " +
                                                   std::to_string(rig.neutral.V.rows()));
                face.add(m);
            }
            face.triangles = read.triangles;
            if (face.empty()) throw FormatError(*layout, "no markers bound to vertices");
            Positions jig = rig.jig_rest;
            for (const auto& m : rig.layout.markers())
                if (m.group == MarkerGroup::Jig) face.add(m);
            rig.layout = face;
            rig.jig_rest = jig;
            return rig;
        }
        return procedural_rig();
    }
    return load_rig(spec, layout);
}

}  // namespace mofrag::sim
