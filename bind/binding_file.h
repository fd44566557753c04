#pragma once
// A binding file: one studio's markers bound to one face mesh (written by `mofrag bind`,
// read by every command that drives a face through --binding). JSON, versioned; the format
// is documented in the README ("The binding file").
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <filesystem>
#include <string>
#include <vector>

#include "core/marker_frame.h"
#include "core/marker_layout.h"
#include "deform/face_binding.h"

namespace mofrag::bind {

inline constexpr int kBindingVersion = 1;

/// A similarity transform y = scale · R x + t (take space, mm → mesh space, mm).
struct Similarity {
    double scale = 1;
    Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
    Eigen::Vector3d t = Eigen::Vector3d::Zero();
    Eigen::Vector3d apply(const Eigen::Vector3d& x) const { return scale * (R * x) + t; }
};

/// One skin marker bound to the mesh.
struct BoundMarker {
    std::string name;
    MarkerGroup group = MarkerGroup::Other;
    int vertex = 0;                                    ///< mesh vertex nearest to the bound surface point
    double distance_mm = 0;                            ///< fitted marker to the mesh surface, mm
    Eigen::Vector3d head = Eigen::Vector3d::Zero();    ///< actor's neutral marker, head space (rigid in mesh space), mm
    Eigen::Vector3d surface = Eigen::Vector3d::Zero(); ///< bound point on the surface, mesh space, mm
};

/// One rigid head (jig) marker.
struct JigMarker {
    std::string name;
    Eigen::Vector3d rest = Eigen::Vector3d::Zero();  ///< rigid (unscaled) placement in mesh space, mm
};

/// The contents of a binding file. Mesh space: the OBJ's coordinates × mesh_units_mm (mm).
struct Binding {
    int version = kBindingVersion;
    std::filesystem::path mesh;       ///< the OBJ; relative to the binding file in the file, absolute once read
    double mesh_units_mm = 1;         ///< mm per OBJ unit (10 for cm)
    char up_axis = 'y';               ///< the mesh's up axis: 'x', 'y' or 'z'
    std::string take;                 ///< the take that was bound (for messages)
    std::int64_t neutral_frame = 0;   ///< its frame used as the neutral face
    Similarity take_to_mesh;          ///< take space (mm) → mesh space (mm), with scale
    std::vector<BoundMarker> markers; ///< skin markers, in the take's order
    std::vector<JigMarker> jig;       ///< rigid head markers
    double flag_threshold_mm = 0;     ///< markers farther than this from the surface were flagged
};

/// Writes `b` to `path` (JSON); the mesh path is stored relative to the file's folder.
/// Throws IoError.
void write_binding(const std::filesystem::path& path, const Binding& b);
/// Reads a binding file; `mesh` comes back resolved against the file's folder. Throws
/// IoError, FormatError (path and the field that is wrong).
Binding read_binding(const std::filesystem::path& path);

/// The marker layout of a binding: skin markers (group, vertex) then jig markers (group jig).
MarkerLayout binding_layout(const Binding& b);

/// The face a binding describes: its mesh read and scaled to mm, the skin markers at their
/// vertices, the jig at its rest positions, the warp from the actor's head space onto the
/// mesh and the mesh's rigid parts. `source` names the binding file in messages. Throws
/// IoError (a missing mesh, naming the binding), FormatError.
deform::FaceBinding face_binding(const Binding& b, const std::string& source);

/// Throws FormatError (naming `take_path` and up to 8 missing names) when the take's
/// markers do not include every marker of the binding.
void check_take_markers(const Binding& b, const MarkerLayout& take_layout, const std::string& take_path,
                        const std::string& binding_path);

}  // namespace mofrag::bind
