#pragma once
// Mesh parts that are not skin (eyes, teeth, gums, tongue): they do not follow the skin
// surface but move rigidly with the head or with the jaw.
#include <string>
#include <vector>

#include "core/marker_frame.h"
#include "core/mesh.h"

namespace mofrag::deform {

/// A part of the mesh whose vertices move as one rigid body.
struct RigidPart {
    enum class Follows { head, jaw };
    std::string name;           ///< an OBJ group / material name, or "component N"
    std::vector<int> vertices;  ///< mesh vertex indices, ascending, no repeats
    Follows follows = Follows::head;
};

/// The parts of `mesh` that are not skin, given the skin markers' rest positions (mesh
/// space, mm). Empty when the mesh is one skin surface.
std::vector<RigidPart> find_rigid_parts(const Mesh& mesh, const Positions& skin_rest);

}  // namespace mofrag::deform
