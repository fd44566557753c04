#include "live/faces.h"

#include "core/error.h"
#include "replay/layout_json.h"
#include "replay/obj.h"

namespace mofrag::live {

deform::FaceBinding rig_binding(const sim::FaceRig& rig) {
    return deform::bind_layout(std::make_shared<const Mesh>(rig.neutral), rig.layout, rig.jig_rest, rig.name,
                               rig.name + " rig layout");
}

std::shared_ptr<const deform::FaceBinding> load_face(const std::string& rig,
                                                     const std::optional<std::filesystem::path>& mesh,
                                                     const std::optional<std::filesystem::path>& layout) {
    if (mesh) {
        if (!layout) throw UsageError("--mesh needs --layout (a layout JSON binding markers to vertices)");
        auto m = std::make_shared<const Mesh>(replay::read_obj(*mesh));
        return std::make_shared<const deform::FaceBinding>(deform::bind_layout(
            m, replay::read_layout_json(*layout), Positions(0, 3), mesh->filename().string(), layout->string()));
    }
    if (rig == "none") return nullptr;
    return std::make_shared<const deform::FaceBinding>(rig_binding(sim::rig_from_spec(rig, layout)));
}

std::unique_ptr<Engine> make_engine(const MarkerLayout& layout, double rate_hz, const EngineOptions& options,
                                    std::shared_ptr<const deform::FaceBinding> face, const Clock* clock,
                                    std::string* note) {
    if (face) {
        try {
            return std::make_unique<Engine>(layout, rate_hz, options, face, clock);
        } catch (const std::exception& e) {
            if (note) *note = e.what();
        }
    }
    return std::make_unique<Engine>(layout, rate_hz, options, nullptr, clock);
}

}  // namespace mofrag::live
