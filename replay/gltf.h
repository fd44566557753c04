#pragma once
// glTF 2.0 binary (.glb) with morph-target animation: a face mesh with one morph target per
// ARKit shape, its weights over time and the head's rotation and translation on the mesh's
// node, as Blender, Unity and Unreal import it (Khronos glTF 2.0 specification).
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <filesystem>
#include <string>
#include <vector>

#include "core/arkit.h"
#include "core/mesh.h"

namespace mofrag::replay {

/// A blendshape rig with ARKit-named shapes, in the OBJ's own units.
struct ArkitRig {
    Mesh neutral;                             ///< the face at rest, OBJ units
    std::vector<int> shapes;                  ///< ARKit index (0..51, Live Link order) of each target
    std::vector<Eigen::MatrixX3d> deltas;     ///< per target: #vertices × 3 offsets from the neutral, OBJ units
    std::vector<std::string> sources;         ///< per target: the OBJ file(s) it came from
    std::filesystem::path neutral_path;
};

/// Reads a rig folder: the neutral OBJ (`neutral` if given, else the one named *neutral*.obj)
/// and every OBJ named as an ARKit shape (arkit_shape_index: "jawOpen", "eyeBlink_L", …). A
/// shape ARKit has once but the rig has per side ("browInnerUp_L" + "browInnerUp_R" for
/// BrowInnerUp, "cheekPuff_L" + "_R" for CheekPuff) is the sum of the two sides. Other OBJs are
/// ignored. Targets come in Live Link order. Throws IoError (no folder, no neutral), FormatError
/// (a shape whose vertex count differs from the neutral's).
ArkitRig read_arkit_rig(const std::filesystem::path& dir, const std::filesystem::path& neutral = {});

/// A head rotation given as yaw, pitch, roll (rad; FaceWeights::head_ypr_rad) in a glTF frame
/// (+Y up, +Z out of the face, +X to the face's left): yaw about +Y, then pitch about the turned
/// +X, then roll about the turned +Z (R = Ry(yaw) · Rx(pitch) · Rz(roll)).
Eigen::Quaterniond head_rotation(const Eigen::Vector3d& ypr_rad);

/// Settings of write_glb_animation.
struct GltfExportOptions {
    double mm_per_unit = 1;          ///< mm per mesh unit: head translation (mm) is divided by it
    std::string mesh_name = "face";
    std::string animation_name = "take";
    bool valid(std::string* why) const;
};

/// Writes `rig` with its morph targets (named in mesh.extras.targetNames by their Live Link
/// names) and `frames` as one animation: weights (frames' times relative to the first, s),
/// the head's rotation (head_rotation) and translation (head_translation_mm / mm_per_unit) on
/// the mesh's node; LINEAR samplers. Written beside `path` and renamed into place. Throws
/// UsageError (bad options, no frames), IoError.
void write_glb_animation(const std::filesystem::path& path, const ArkitRig& rig, const std::vector<FaceWeights>& frames,
                         const GltfExportOptions& options);

}  // namespace mofrag::replay
