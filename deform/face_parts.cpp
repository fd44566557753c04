#include "deform/face_parts.h"

namespace mofrag::deform {

std::vector<RigidPart> find_rigid_parts(const Mesh&, const Positions&) { return {}; }

}  // namespace mofrag::deform
