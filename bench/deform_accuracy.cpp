// Accuracy of the deformers on real facial motion: ICT FaceKit expressions (ARKit shapes) as
// ground truth, the neutral mesh driven from 64 marker positions alone. Prints JSON.
#include <chrono>
#include <cstdio>
#include <iostream>

#include "bench/deform_ict.h"
#include "deform/deformer.h"

using namespace mofrag;

namespace {

struct Stats {
    double mean = 0, p95 = 0, max = 0;
};

Stats stats(std::vector<double> e) {
    Stats s;
    if (e.empty()) return s;
    for (double x : e) s.mean += x;
    s.mean /= static_cast<double>(e.size());
    std::sort(e.begin(), e.end());
    s.p95 = e[static_cast<size_t>(0.95 * static_cast<double>(e.size() - 1))];
    s.max = e.back();
    return s;
}

nlohmann::json to_json(const Stats& s) { return {{"mean_mm", s.mean}, {"p95_mm", s.p95}, {"max_mm", s.max}}; }

}  // namespace

int main() {
    if (!std::filesystem::exists(bench::ict_dir() / "generic_neutral_mesh.obj")) {
        std::cerr << "ICT FaceKit not found under " << bench::ict_dir() << " (set MOFRAG_SHARED_DATA)\n";
        return 1;
    }
    const bench::IctFace face = bench::ict_face();
    const auto expressions = bench::ict_expressions();
    std::map<std::string, Eigen::MatrixX3d> shapes;
    for (const auto& [name, ex] : expressions)
        for (const auto& [shape, w] : ex)
            if (!shapes.count(shape)) shapes[shape] = bench::read_ict(shape).V;
    std::vector<Eigen::MatrixX3d> truth;
    for (const auto& [name, ex] : expressions) {
        Eigen::MatrixX3d V = face.mesh.V;
        for (const auto& [shape, w] : ex) V += w * (shapes[shape] - face.mesh.V);
        truth.push_back(V);
    }
    nlohmann::json out;
    out["mesh_vertices"] = face.mesh.vertex_count();
    out["face_vertices"] = bench::kNarrowFace;
    out["lip_region_vertices"] = face.lip_region.size();
    out["markers"] = face.layout.size();
    out["markers_per_lip"] = face.layout.indices_in(MarkerGroup::LipUpper).size();
    out["min_marker_spacing_mm"] = face.min_marker_spacing;
    out["min_marker_spacing_off_lips_mm"] = face.min_spacing_off_lips;
    out["expressions"] = expressions.size();
    std::vector<char> is_lip(static_cast<size_t>(bench::kNarrowFace), 0);
    for (int v : face.lip_region) is_lip[static_cast<size_t>(v)] = 1;
    const std::vector<SampleState> valid(static_cast<size_t>(face.layout.size()), SampleState::Measured);
    for (deform::Method m : {deform::Method::Bids, deform::Method::Rbf, deform::Method::Linear}) {
        const auto t0 = std::chrono::steady_clock::now();
        auto d = deform::make_deformer(m, face.mesh, face.layout, face.rest);
        const double setup = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        Eigen::MatrixX3d V(face.mesh.V.rows(), 3);
        std::vector<double> all, lips;
        nlohmann::json per;
        for (size_t e = 0; e < expressions.size(); ++e) {
            Positions P(face.layout.size(), 3);
            for (int i = 0; i < face.layout.size(); ++i) P.row(i) = truth[e].row(*face.layout[i].vertex);
            d->deform(P, valid, V);
            std::vector<double> ex;
            for (int v = 0; v < bench::kNarrowFace; ++v) {
                const double err = (V.row(v) - truth[e].row(v)).norm();
                ex.push_back(err);
                all.push_back(err);
                if (is_lip[static_cast<size_t>(v)]) lips.push_back(err);
            }
            per[expressions[e].first] = stats(ex).mean;
        }
        nlohmann::json r;
        r["setup_s"] = setup;
        r["face"] = to_json(stats(all));
        r["lips"] = to_json(stats(lips));
        r["mean_mm_per_expression"] = per;
        r["control_triangles"] = d->control_triangles().rows();
        out["methods"][std::string(deform::method_name(m))] = r;
    }
    // Largest true motion, for scale.
    std::vector<double> motion;
    for (const auto& T : truth)
        for (int v = 0; v < bench::kNarrowFace; ++v) motion.push_back((T.row(v) - face.mesh.V.row(v)).norm());
    out["true_motion"] = to_json(stats(motion));
    std::cout << out.dump(2) << '\n';
    return 0;
}
