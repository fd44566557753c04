#pragma once
// Mesh parts that are not skin (eyes, teeth, gums, tongue): they do not follow the skin
// surface but move rigidly with the head or with the jaw.
//
// The rule (find_rigid_parts):
// 1. Pieces are connected components of the mesh (faces sharing vertices) and, when the mesh
//    has face groups (OBJ `g`/`o`/`usemtl`, Mesh::group_names), the groups within them.
// 2. A group name is non-skin (geometry::classify_part) when it contains eye, teeth, tooth, gum, tongue, iris, sclera,
//    lash, cornea, lacrimal or pupil (any case), unless it contains lid, brow or socket
//    (eyelids, eyebrows and eye sockets are skin).
// 3. Each skin marker lies on the mesh vertex nearest to its rest position, preferring
//    vertices that are not only in non-skin-named groups (a lid marker nearer to the eyeball
//    than to the lid stays on the lid). The components the markers lie on are skin.
// 4. Rigid: every vertex of a component no marker lies on, and, on a skin component, the
//    vertices whose faces all belong to non-skin-named groups no marker lies on. The eyes
//    are never part of the skin the deformer drives, so the lids are not pulled onto them.
// 5. Jaw or head: a name with lower / jaw / mandib follows the jaw, upper / maxill the head, a
//    tongue (without gums or teeth in the name) the jaw. Other mouth pieces (teeth, gums,
//    tongue) are split at the widest gap between the mean heights (mesh +Y, the mofrag mesh
//    convention) of the teeth pieces: below follows the jaw, above the head (by the mean
//    height); a piece other than teeth with at least a quarter of its vertices on each side
//    (gums and tongue in one surface) is cut there. A name with lash follows the skin: each
//    eyelash rides the lid skin it grows from (live: the skin vertices nearest to it), so it
//    stays on the lid as the lid moves. Everything else (eyes, a separate scalp) follows the head.
// 6. Pieces with the same name and the same motion form one part; a name with parts of both
//    kinds gets " upper" / " lower".
// A binding may also list its parts explicitly: FaceBinding::rigid_parts is what the live
// face applies, and bind_layout fills it with find_rigid_parts.
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/marker_frame.h"
#include "core/mesh.h"

namespace mofrag::deform {

/// A part of the mesh whose vertices move as one rigid body.
struct RigidPart {
    /// head: rigid with the head; jaw: rigid with the jaw; skin: carried by the skin nearest
    /// to it (eyelashes on their lids).
    enum class Follows { head, jaw, skin };
    std::string name;           ///< an OBJ group / material name, or "component N"
    std::vector<int> vertices;  ///< mesh vertex indices, ascending, no repeats
    Follows follows = Follows::head;
};

/// "head", "jaw" or "skin".
std::string_view follows_name(RigidPart::Follows f);
/// Inverse of follows_name; std::nullopt for an unknown name.
std::optional<RigidPart::Follows> follows_from_name(std::string_view name);

/// The parts of `mesh` that are not skin (rules above), given the skin markers' rest
/// positions (#markers × 3, mm, mesh space). Empty when the mesh is one skin surface.
std::vector<RigidPart> find_rigid_parts(const Mesh& mesh, const Positions& skin_rest);

}  // namespace mofrag::deform
