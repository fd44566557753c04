#include "deform/face_binding.h"

#include <vector>

#include "core/error.h"

namespace mofrag::deform {

bool FaceBinding::valid(std::string* why) const {
    auto fail = [&](const std::string& w) {
        if (why) *why = "face " + name + ": " + w;
        return false;
    };
    if (!mesh || mesh->vertex_count() == 0) return fail("no mesh");
    if (face.size() < 3) return fail("fewer than 3 markers are bound to the mesh");
    if (rest.rows() != face.size()) return fail("rest positions do not match the markers");
    if (!rest.allFinite()) return fail("a rest position is not finite");
    if (jig_rest.rows() != 0 && jig_rest.rows() != jig.size()) return fail("jig rest positions do not match the jig markers");
    for (const RigidPart& p : rigid_parts)
        for (int v : p.vertices)
            if (v < 0 || v >= mesh->vertex_count())
                return fail("rigid part " + p.name + " names vertex " + std::to_string(v) + ", the mesh has " +
                            std::to_string(mesh->vertex_count()));
    return true;
}

FaceBinding bind_layout(std::shared_ptr<const Mesh> mesh, const MarkerLayout& layout, const Positions& jig_rest,
                        const std::string& name, const std::string& layout_source) {
    if (!mesh) throw UsageError("bind_layout: no mesh");
    FaceBinding b;
    b.name = name;
    std::vector<MarkerInfo> face, jig;
    std::vector<int> vertices;
    for (const MarkerInfo& m : layout.markers()) {
        if (m.group == MarkerGroup::Jig) {
            jig.push_back(m);
            continue;
        }
        if (!m.vertex) continue;
        if (*m.vertex < 0 || *m.vertex >= mesh->vertex_count())
            throw FormatError(layout_source, "marker " + m.name + " is bound to vertex " + std::to_string(*m.vertex) +
                                                 ", but the mesh has " + std::to_string(mesh->vertex_count()) +
                                                 " vertices");
        face.push_back(m);
        vertices.push_back(*m.vertex);
    }
    b.face = MarkerLayout(face);
    b.jig = MarkerLayout(jig);
    b.rest.resize(static_cast<Eigen::Index>(vertices.size()), 3);
    for (size_t k = 0; k < vertices.size(); ++k) b.rest.row(static_cast<Eigen::Index>(k)) = mesh->V.row(vertices[k]);
    if (jig_rest.rows() == b.jig.size()) b.jig_rest = jig_rest;
    else b.jig_rest.resize(0, 3);
    b.rigid_parts = find_rigid_parts(*mesh, b.rest);
    b.mesh = std::move(mesh);
    return b;
}

std::unique_ptr<Deformer> make_deformer(Method method, const FaceBinding& face, const DeformOptions& options) {
    std::string why;
    if (!face.valid(&why)) throw UsageError(why);
    // A face whose jig rest is known is driven in head space (live::Face).
    DeformOptions o = options;
    o.head_space = options.head_space || (options.jig_head_space && face.has_jig_rest());
    return make_deformer(method, *face.mesh, face.face, face.rest, o);
}

}  // namespace mofrag::deform
