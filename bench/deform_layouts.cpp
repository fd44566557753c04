// The broad deformation benchmark (bench/deform_layouts.h): seeded random layouts on the ICT
// FaceKit and the procedural rig, driven through live::Face by ARKit expressions and speech,
// for bids, rbf and linear. Prints JSON (and a table on stderr).
//   bench_deform_layouts [--ict-layouts N] [--procedural-layouts N] [--ramp F] [--speech F]
//                        [--methods bids,rbf,linear] [--no-unfold] [--no-mouth-strip] …
// The switches turn the face stage's heuristics off (deform::DeformOptions).
#include <cstdio>
#include <cstring>
#include <iostream>
#include <map>
#include <nlohmann/json.hpp>
#include <string>

#include "bench/deform_layouts.h"
#include "deform/bids.h"

using namespace mofrag;

int main(int argc, char** argv) {
    std::string only;  // one layout id, e.g. ict_3
    bool detail = false;  // the worst vertices of each run
    int n_ict = 20, n_proc = 4, ramp = 8, speech = 180;
    std::vector<deform::Method> methods = {deform::Method::Bids, deform::Method::Rbf, deform::Method::Linear};
    deform::DeformOptions o;
    o.threads = 2;
    for (int i = 1; i < argc; ++i) {
        const std::string a = argv[i];
        auto next = [&] { return i + 1 < argc ? std::string(argv[++i]) : std::string(); };
        if (a == "--ict-layouts") n_ict = std::stoi(next());
        else if (a == "--procedural-layouts") n_proc = std::stoi(next());
        else if (a == "--ramp") ramp = std::stoi(next());
        else if (a == "--speech") speech = std::stoi(next());
        else if (a == "--threads") o.threads = std::stoi(next());
        else if (bench::deform_switch(a, o)) continue;
        else if (a == "--only") only = next();
        else if (a == "--detail") detail = true;
        else if (a == "--methods") {
            methods.clear();
            std::string s = next();
            for (size_t p = 0; p <= s.size();) {
                const size_t q = std::min(s.find(',', p), s.size());
                if (auto m = deform::method_from_name(s.substr(p, q - p))) methods.push_back(*m);
                p = q + 1;
            }
        } else {
            std::cerr << "unknown argument " << a << '\n';
            return 2;
        }
    }
    const char* env = std::getenv("MOFRAG_SHARED_DATA");
    const std::filesystem::path ict = std::filesystem::path(env ? env : MOFRAG_DEFAULT_SHARED_DATA) / "meshes" / "ict-facekit";
    std::vector<bench::Subject> subjects;
    if (n_ict > 0) {
        if (!std::filesystem::exists(ict / "generic_neutral_mesh.obj")) {
            std::cerr << "ICT FaceKit not found under " << ict << " (set MOFRAG_SHARED_DATA)\n";
            return 1;
        }
        subjects.push_back(bench::ict_subject(ict));
    }
    if (n_proc > 0) subjects.push_back(bench::procedural_subject());
    nlohmann::json out;
    out["ramp_frames"] = ramp;
    out["speech_frames"] = speech;
    out["options"] = {{"unfold", o.unfold}, {"lip_sides", o.lip_sides}, {"other_lip_fallback", o.other_lip_fallback},
                      {"mouth_inside", o.mouth_inside}, {"mouth_strip", o.mouth_strip}, {"jig_head_space", o.jig_head_space}};
    std::fprintf(stderr, "%-12s %-6s %3s %2s %-4s %-3s %-3s | %6s %6s %6s %6s %5s %4s %6s %6s\n", "layout", "method", "mk", "lp",
                 "jaw", "hb", "off", "face", "lips", "p99", "max", ">5mm", "pops", "jump", "ms");
    for (const bench::Subject& s : subjects) {
        const int n = s.name == "ict" ? n_ict : n_proc;
        const auto specs = bench::layout_specs(n, s.name == "ict" ? 20261225u : 7u);
        const bench::WeightSequence take = bench::expression_sequence(s.rig, ramp, speech);
        for (size_t k = 0; k < specs.size(); ++k) {
            const bench::BenchLayout L = bench::random_layout(s, specs[k]);
            const std::string id = s.name + "_" + std::to_string(k);
            if (!only.empty() && id != only) continue;
            nlohmann::json j;
            j["markers"] = L.vertex.size();
            j["per_lip"] = specs[k].per_lip;
            j["jaw_line"] = specs[k].jaw_line;
            j["head_band"] = specs[k].head_band;
            j["corners"] = specs[k].corners;
            j["off_skin_mm"] = specs[k].off_skin_mm;
            for (deform::Method m : methods) {
                std::vector<double> worst(static_cast<size_t>(s.mesh->vertex_count()), 0);
                std::vector<int> when(worst.size(), 0);
                std::vector<char> inside(worst.size(), 0), strip(worst.size(), 0);
                std::vector<Eigen::Vector3d> ours(worst.size()), truth_d(worst.size());
                std::vector<deform::SurfaceAttachment> att;
                auto look = [&](const live::Face& face, const Eigen::MatrixX3d& truth, int frame) {
                    if (frame == 0) {
                        for (int v : face.mouth_inside_vertices()) inside[static_cast<size_t>(v)] = 1;
                        for (int v : face.mouth_strip_vertices()) strip[static_cast<size_t>(v)] = 1;
                        if (const auto* b = dynamic_cast<const deform::BidsDeformer*>(&face.deformer())) att = b->attachments();
                    }
                    for (size_t v = 0; v < worst.size(); ++v) {
                        if (!s.face_area[v]) continue;
                        const double e = (face.vertices().row(static_cast<Eigen::Index>(v)) - truth.row(static_cast<Eigen::Index>(v))).norm();
                        if (e > worst[v]) {
                            worst[v] = e, when[v] = frame;
                            const auto i = static_cast<Eigen::Index>(v);
                            ours[v] = (face.vertices().row(i) - s.mesh->V.row(i)).transpose();
                            truth_d[v] = (truth.row(i) - s.mesh->V.row(i)).transpose();
                        }
                    }
                };
                const bench::LayoutResult r = detail ? bench::evaluate(s, L, m, o, take, look) : bench::evaluate(s, L, m, o, take);
                if (detail) {
                    std::vector<int> order(worst.size());
                    for (size_t v = 0; v < order.size(); ++v) order[v] = static_cast<int>(v);
                    std::sort(order.begin(), order.end(), [&](int a, int b) { return worst[static_cast<size_t>(a)] > worst[static_cast<size_t>(b)]; });
                    std::map<int, int> frames;
                    for (size_t v = 0; v < worst.size(); ++v) if (worst[v] > 5) ++frames[when[v]];
                    std::fprintf(stderr, "frames with vertices > 5 mm:");
                    for (auto [f, c] : frames) std::fprintf(stderr, " %d:%d", f, c);
                    std::fprintf(stderr, "\n");
                    for (int i = 0; i < 25; ++i) {
                        const int v = order[static_cast<size_t>(i)];
                        const auto x = s.mesh->V.row(v);
                        const size_t u = static_cast<size_t>(v);
                        std::fprintf(stderr, "  v %5d (%6.1f %6.1f %6.1f) err %6.2f at %3d side %2d lips %d inside %d strip %d ours (%5.1f %5.1f %5.1f) true (%5.1f %5.1f %5.1f)", v, x(0), x(1), x(2),
                                     worst[u], when[u], s.lip_side[u], s.lips[u], inside[u], strip[u], ours[u].x(), ours[u].y(), ours[u].z(),
                                     truth_d[u].x(), truth_d[u].y(), truth_d[u].z());
                        if (!att.empty())
                            std::fprintf(stderr, " patch %d w %.2f d %.1f off (%.1f %.1f %.1f)", att[u].patch, att[u].weight, att[u].distance,
                                         att[u].offset.x(), att[u].offset.y(), att[u].offset.z());
                        std::fprintf(stderr, "\n");
                    }
                }
                j[std::string(deform::method_name(m))] = {
                    {"face_mean_mm", r.face_mean_mm}, {"lip_mean_mm", r.lip_mean_mm}, {"p99_mm", r.p99_mm},
                    {"max_mm", r.max_mm}, {"vertices_over_5mm", r.vertices_over_5mm}, {"pop_frames", r.pop_frames},
                    {"worst_jump_mm", r.worst_jump_mm}, {"worst_excess_mm", r.worst_excess_mm},
                    {"worst_vertex", r.worst_vertex}, {"worst_frame", r.worst_frame}, {"setup_s", r.setup_s}, {"ms_per_frame", r.ms_per_frame}, {"frames", r.frames}};
                std::fprintf(stderr, "%-12s %-6s %3zu %2d %-4s %-3s %-3.0f | %6.3f %6.3f %6.2f %6.2f %5d %4d %6.2f %6.2f\n", id.c_str(),
                             std::string(deform::method_name(m)).c_str(), L.vertex.size(), specs[k].per_lip,
                             specs[k].jaw_line ? "yes" : "no", specs[k].head_band ? "yes" : "no", specs[k].off_skin_mm,
                             r.face_mean_mm, r.lip_mean_mm, r.p99_mm, r.max_mm, r.vertices_over_5mm, r.pop_frames,
                             r.worst_jump_mm, r.ms_per_frame);
            }
            out["layouts"][id] = j;
        }
    }
    std::cout << out.dump(2) << '\n';
    return 0;
}
