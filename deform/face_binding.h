#pragma once
// One face binding: a mesh, the markers bound to it and their rest pose in mesh space, the
// rigid head markers (jig) and, optionally, a retargeting warp from the actor's head space
// to the mesh. Every command that drives a face (deform, synth, view, render, demo and the
// live engine) builds one of these and nothing else.
#include <Eigen/Core>
#include <memory>
#include <string>
#include <vector>

#include "core/marker_frame.h"
#include "core/marker_layout.h"
#include "core/mesh.h"
#include "deform/deformer.h"
#include "deform/face_parts.h"
#include "deform/retarget.h"

namespace mofrag::deform {

/// A face to drive. Mesh space is the space of `mesh`, mm.
struct FaceBinding {
    std::string name;                          ///< for messages: "procedural", a rig folder, an OBJ
    std::shared_ptr<const Mesh> mesh;          ///< neutral mesh, mm, mesh space
    MarkerLayout face;                         ///< skin markers, in deformer row order (no jig)
    Positions rest;                            ///< #face × 3, mm, mesh space: the markers at rest
    MarkerLayout jig;                          ///< rigid head markers (never part of the surface)
    Positions jig_rest;                        ///< #jig × 3, mm, mesh space; 0 rows = not known
    /// Actor head space → mesh space for the skin markers; null = the actor is in mesh space.
    std::shared_ptr<const RetargetWarp> warp;
    /// Mesh parts that are not skin; their vertices move rigidly (head or jaw), not with the surface.
    std::vector<RigidPart> rigid_parts;

    /// False (and *why) for a binding a deformer cannot be built on: no mesh, fewer than 3
    /// skin markers, rest rows that do not match, non-finite rest positions.
    bool valid(std::string* why) const;
    /// True when the jig's rest positions in mesh space are known (≥ 3 of them).
    bool has_jig_rest() const { return jig_rest.rows() >= 3 && jig_rest.rows() == jig.size(); }
};

/// Binds the markers of `layout` that name a mesh vertex (`vertex`) to that vertex: rest =
/// mesh->V of it. Jig-group markers go to `jig`, with `jig_rest` (#jig × 3, mesh space, in
/// the order they appear in the layout) when given. Markers with neither are left out.
/// rigid_parts = find_rigid_parts(*mesh, rest).
/// Throws FormatError (naming `layout_source` and the marker) for a vertex outside the mesh.
FaceBinding bind_layout(std::shared_ptr<const Mesh> mesh, const MarkerLayout& layout,
                        const Positions& jig_rest = Positions(0, 3), const std::string& name = "",
                        const std::string& layout_source = "layout");

/// The deformer of a binding (its skin markers at their rest positions). With the jig's rest
/// known the markers are in head space (the jig is the head), and options.head_space is set.
/// Throws UsageError for an invalid binding, mofrag::Error as make_deformer does.
std::unique_ptr<Deformer> make_deformer(Method method, const FaceBinding& face, const DeformOptions& options = {});

}  // namespace mofrag::deform
