#pragma once
#include <Eigen/Core>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "core/marker_frame.h"
#include "core/marker_layout.h"
#include "core/mesh.h"

namespace mofrag::sim {

/// ARKit blendshape weights by name (usually in [0, 1]); names not in the map are 0.
using ArkitWeights = std::map<std::string, double>;

/// A face rig: neutral mesh, markers bound to it, and named linear expression shapes.
/// Mesh space: mm, +Y up, +Z forward (the face looks along +Z), +X the subject's left.
struct FaceRig {
    std::string name;     ///< "procedural" or the folder it was loaded from
    Mesh neutral;         ///< neutral face, mm, mesh space
    /// 66 face markers (each bound to a vertex of `neutral`) followed by the 7 head-jig
    /// markers (group Jig, unbound: they sit on a rigid frame above the forehead).
    MarkerLayout layout;
    /// #jig markers × 3, mm, mesh space: rest positions of the Jig-group markers, in the
    /// order they appear in `layout`.
    Positions jig_rest;
    std::vector<std::string> shape_names;      ///< ARKit names, e.g. "jawOpen", "mouthSmile_L"
    std::vector<Eigen::MatrixX3d> shape_deltas;  ///< per shape: #V × 3 displacement from neutral, mm

    int shape_count() const { return static_cast<int>(shape_names.size()); }
    /// Index of a shape by exact name, or std::nullopt.
    std::optional<int> shape_index(const std::string& name) const;
};

/// The embedded default rig: a parametric head (~20k vertices; skull, brows, eye sockets,
/// nose, cheeks, lips with a real mouth slit, chin, jaw) with analytic ARKit-named shapes
/// and a 66 + 7 marker layout. Deterministic: the same mesh on every call.
FaceRig procedural_rig();

/// Loads a rig from `dir`: a neutral OBJ (generic_neutral_mesh.obj, neutral.obj, or the one
/// OBJ whose name contains "neutral") and one OBJ per ARKit-named shape of the same topology
/// (absolute positions; delta = shape − neutral). Centimetre meshes (head < 60 units tall)
/// are scaled to mm. `layout` is a layout JSON (replay/layout_json.h) with vertex bindings;
/// without one, a 66-marker optical layout is placed automatically (landmarks from
/// vertex_indices.json when present, else from the jawOpen / mouthSmile shapes) plus the
/// 7-marker jig. Throws IoError / FormatError (topology mismatch names both files).
FaceRig load_rig(const std::filesystem::path& dir,
                 const std::optional<std::filesystem::path>& layout = {});

/// "procedural" → procedural_rig(), otherwise load_rig(spec, layout).
FaceRig rig_from_spec(const std::string& spec,
                      const std::optional<std::filesystem::path>& layout = {});

/// Weights as a vector in the rig's shape order (#shapes). Throws mofrag::Error naming an
/// unknown shape.
Eigen::VectorXd weight_vector(const FaceRig& rig, const ArkitWeights& weights);

/// Posed vertices: neutral + Σ w_k · delta_k. #V × 3, mm, mesh space. Throws mofrag::Error
/// for an unknown shape name.
Eigen::MatrixX3d posed_vertices(const FaceRig& rig, const ArkitWeights& weights);
/// Same with weights in the rig's shape order (#shapes); allocates only the result.
Eigen::MatrixX3d posed_vertices(const FaceRig& rig, const Eigen::VectorXd& w);

/// Marker positions of a pose: #layout markers × 3, mm, mesh space (head space). Face
/// markers take their bound vertex of the posed mesh, jig markers their rest position.
Positions marker_positions(const FaceRig& rig, const ArkitWeights& weights);
/// Same with weights in the rig's shape order; writes into `out` (#markers × 3). Per-frame:
/// allocation-free once `out` has the right size.
void marker_positions(const FaceRig& rig, const Eigen::VectorXd& w, Positions& out);

/// Landmarks of a face in mesh space (mm) from which a marker layout is placed.
struct FaceFrame {
    Eigen::Vector3d mouth_left, mouth_right;  ///< mouth corners (+X = subject's left)
    Eigen::Vector3d nose_tip;
    Eigen::Vector3d chin;
    Eigen::Vector3d eye_left, eye_right;      ///< eye centres
};

/// Places the typical 66-marker optical layout (forehead row, brows, nose, cheeks,
/// nasolabial folds, 8 + 8 lip markers, chin, jaw line) on `mesh`, bound to the front-most
/// vertex under each target. `lower_jaw`: #V, how much each vertex moves with the jaw
/// (0..1; used to keep upper- and lower-lip markers on their own lip); empty = unknown.
/// Appends the 7 jig markers; their rest positions go to `jig_rest`.
MarkerLayout place_layout(const Mesh& mesh, const FaceFrame& frame,
                          const Eigen::VectorXd& lower_jaw, Positions* jig_rest);

/// The 7 jig markers' rest positions (#7 × 3, mm): the standard jig of the procedural face,
/// scaled by `scale` and shifted so the procedural origin lands on (cx, y0, z0).
Positions jig_template(double cx, double y0, double z0, double scale);
/// Name of jig marker k (0..6): "JIG1" … "JIG7".
std::string jig_name(int k);

}  // namespace mofrag::sim
