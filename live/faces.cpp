#include "live/faces.h"

#include "bind/binding_file.h"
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
                                                     const std::optional<std::filesystem::path>& layout,
                                                     const std::optional<std::filesystem::path>& binding) {
    if (binding) {
        if (mesh) throw UsageError("--binding names its own mesh: give --binding or --mesh, not both");
        if (layout) throw UsageError("--binding holds its own layout: give --binding or --layout, not both");
        const bind::Binding b = bind::read_binding(*binding);
        return std::make_shared<const deform::FaceBinding>(bind::face_binding(b, binding->string()));
    }
    if (mesh) {
        if (!layout) throw UsageError("--mesh needs --layout (a layout JSON binding markers to vertices)");
        auto m = std::make_shared<const Mesh>(replay::read_obj(*mesh));
        return std::make_shared<const deform::FaceBinding>(deform::bind_layout(
            m, replay::read_layout_json(*layout), Positions(0, 3), mesh->filename().string(), layout->string()));
    }
    if (rig == "none") return nullptr;
    return std::make_shared<const deform::FaceBinding>(rig_binding(sim::rig_from_spec(rig, layout)));
}

void require_face_markers(const deform::FaceBinding& face, const MarkerLayout& layout, const std::string& source,
                          const std::string& face_source) {
    std::vector<std::string> missing;
    for (const MarkerLayout* l : {&face.face, &face.jig})
        for (const MarkerInfo& m : l->markers())
            if (!layout.index_of(m.name)) missing.push_back(m.name);
    if (missing.empty()) return;
    std::string list;
    for (size_t i = 0; i < missing.size() && i < 8; ++i) list += (i ? ", " : "") + missing[i];
    if (missing.size() > 8) list += ", …";
    throw FormatError(source, "has no marker named " + list + " (" + std::to_string(missing.size()) + " of the " +
                                  std::to_string(face.face.size() + face.jig.size()) + " markers of " + face_source +
                                  "): a binding is made for one marker set (bind this take with `mofrag bind`)");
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
