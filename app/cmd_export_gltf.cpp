// mofrag export-gltf --rig DIR --weights W.csv --out F.glb: a blendshape rig and a take of
// weights as one glTF 2.0 binary with morph-target and head animation.
#include <cstdio>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>

#include "app/commands.h"
#include "bind/bind.h"
#include "core/error.h"
#include "replay/gltf.h"
#include "replay/live_link_csv.h"

namespace mofrag::app {

namespace {

struct ExportGltfArgs {
    std::string rig, neutral, weights, out, units = "auto";
    double rate = 60;
    bool json = false;
};

int run_export_gltf(const ExportGltfArgs& a) {
    if (!(a.rate > 0 && a.rate <= 1000)) throw UsageError("--rate must be in (0, 1000] frames per second");
    double mm_per_unit = 0;
    if (a.units == "mm") mm_per_unit = 1;
    else if (a.units == "cm") mm_per_unit = 10;
    else if (a.units == "m") mm_per_unit = 1000;
    else if (a.units != "auto") throw UsageError("--mesh-units must be mm, cm, m or auto, not '" + a.units + "'");
    const std::vector<FaceWeights> frames = replay::read_live_link_csv(a.weights, a.rate);
    if (frames.empty()) throw FormatError(a.weights, "no frames");
    const replay::ArkitRig rig = replay::read_arkit_rig(a.rig, a.neutral);
    std::string units_note = "given";
    if (mm_per_unit == 0) mm_per_unit = bind::auto_mesh_units_mm(rig.neutral, &units_note);
    replay::GltfExportOptions options;
    options.mm_per_unit = mm_per_unit;
    replay::write_glb_animation(a.out, rig, frames, options);
    if (a.json) {
        nlohmann::json targets = nlohmann::json::array();
        for (std::size_t t = 0; t < rig.shapes.size(); ++t)
            targets.push_back({{"name", std::string(kArkitShapeNames[static_cast<size_t>(rig.shapes[t])])}, {"from", rig.sources[t]}});
        std::cout << nlohmann::json{{"out", a.out},
                                    {"frames", frames.size()},
                                    {"vertices", rig.neutral.vertex_count()},
                                    {"faces", rig.neutral.face_count()},
                                    {"mm_per_unit", mm_per_unit},
                                    {"units_note", units_note},
                                    {"targets", targets}}
                         .dump()
                  << '\n';
        return 0;
    }
    std::printf("%s: %d vertices, %d faces, %zu morph targets (of %d ARKit shapes), %zu frames at %g Hz\n", a.out.c_str(),
                rig.neutral.vertex_count(), rig.neutral.face_count(), rig.shapes.size(), kArkitShapeCount, frames.size(), a.rate);
    std::printf("mesh units: %g mm per unit (%s); head translation written in mesh units\n", mm_per_unit, units_note.c_str());
    return 0;
}

}  // namespace

void add_export_gltf_command(CLI::App& app, Run& run) {
    auto* sub = app.add_subcommand("export-gltf", "Write a blendshape rig and a take of weights as glTF 2.0 (.glb) with morph-target animation");
    auto a = std::make_shared<ExportGltfArgs>();
    sub->add_option("--rig", a->rig, "DIR: a neutral OBJ (*neutral*.obj) and ARKit-named shape OBJs (jawOpen.obj, eyeBlink_L.obj, …)")->required();
    sub->add_option("--neutral", a->neutral, "the neutral OBJ, when the folder's name for it is another");
    sub->add_option("--weights", a->weights, "W.csv: Live Link Face CSV of weights and head angles")->required();
    sub->add_option("--out", a->out, "F.glb")->required();
    sub->add_option("--rate", a->rate, "frames per second of the CSV's timecodes (default 60)");
    sub->add_option("--mesh-units", a->units, "mm | cm | m | auto (default auto: judged from the neutral's size)");
    sub->add_flag("--json", a->json, "print the summary as JSON");
    sub->callback([&run, a] { run = [a]() -> int { return run_export_gltf(*a); }; });
}

}  // namespace mofrag::app
