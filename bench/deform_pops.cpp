// Pops of a real take in head space (bench/deform_layouts.h take_pops): frames where a vertex
// moves more than 3 × the largest marker step + 1 mm, and the worst one. Prints JSON.
//   bench_deform_pops BINDING.json TAKE.c3d [--no-unfold] [--unfold] [--method bids|rbf|linear]
#include <iostream>
#include <nlohmann/json.hpp>

#include "bench/deform_layouts.h"
#include "live/faces.h"
#include "replay/c3d.h"

using namespace mofrag;

int main(int argc, char** argv) {
    if (argc < 3) {
        std::cerr << "usage: bench_deform_pops BINDING.json TAKE.c3d [--no-unfold] [--unfold] [--method M]\n";
        return 2;
    }
    deform::DeformOptions o;
    o.threads = 2;
    deform::Method method = deform::Method::Bids;
    for (int i = 3; i < argc; ++i) {
        const std::string a = argv[i];
        if (bench::deform_switch(a, o)) continue;
        if (a == "--method" && i + 1 < argc) method = deform::method_from_name(argv[++i]).value_or(method);
        else {
            std::cerr << "unknown argument " << a << '\n';
            return 2;
        }
    }
    const auto face = live::load_face("none", std::nullopt, std::nullopt, argv[1]);
    replay::C3dReadOptions ro;
    ro.warn = [](const std::string&) {};
    const Take take = replay::read_c3d(argv[2], ro);
    const bench::TakePops p = bench::take_pops(face, take, method, o);
    nlohmann::json j = {{"frames", p.frames},          {"pop_frames", p.over},         {"worst_frame", p.worst_frame},
                        {"worst_vertex", p.worst_vertex}, {"worst_jump_mm", p.worst_jump_mm}, {"worst_marker_step_mm", p.worst_step_mm},
                        {"face_ms_per_frame", p.ms_per_frame}, {"unfold", o.unfold}};
    for (const auto& e : p.pops) {
        const auto x = face->mesh->V.row(e.vertex);
        j["pops"].push_back({{"frame", e.frame}, {"vertex", e.vertex}, {"jump_mm", e.jump_mm}, {"marker_step_mm", e.step_mm},
                             {"rest", {x(0), x(1), x(2)}}});
    }
    std::cout << j.dump(1) << '\n';
    return 0;
}
