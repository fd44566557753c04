#pragma once
// A blendshape rig named by ARKit: a folder with a neutral OBJ and one OBJ per expression
// shape, the shape's name as the file's stem (ARKit's "jawOpen", Live Link Face's "JawOpen" or
// a rig's "eyeBlink_L"). Shapes a rig splits into sides where ARKit has one (ICT FaceKit's
// cheekPuff_L/_R, browInnerUp_L/_R) are summed into that one shape; files of other names
// (ICT's cheekRaiser_L/_R, which ARKit does not have) are left out and listed.
#include <Eigen/Core>
#include <array>
#include <filesystem>
#include <string>
#include <vector>

#include "core/arkit.h"
#include "core/mesh.h"

namespace mofrag::solve {

/// A rig: neutral mesh and per-ARKit-shape displacements, mm, mesh space.
struct Rig {
    std::filesystem::path dir;   ///< the folder it was read from
    Mesh neutral;                ///< the neutral mesh, mm (the OBJ × units_mm)
    /// Per ARKit shape (Live Link Face order): #vertices × 3 displacement from the neutral at
    /// weight 1, mm; 0 rows where the rig has no such shape.
    std::array<Eigen::MatrixX3d, kArkitShapeCount> delta;
    /// Per ARKit shape: the files it was made from (stems; two for a summed pair), empty if none.
    std::array<std::vector<std::string>, kArkitShapeCount> sources;
    std::vector<std::string> ignored;  ///< OBJ stems that name no ARKit shape (not used)

    bool has(int shape) const { return delta[static_cast<size_t>(shape)].rows() > 0; }
    int shape_count() const;  ///< ARKit shapes the rig has
};

/// Reads a rig folder; positions × units_mm (10 for a rig in cm). The neutral is `neutral.obj`
/// or the one OBJ whose name contains "neutral" (case-insensitive). Throws IoError (no such
/// folder, an unreadable OBJ), FormatError (no neutral OBJ or more than one, a shape whose
/// vertex count differs from the neutral's, no OBJ named as an ARKit shape).
Rig read_rig(const std::filesystem::path& dir, double units_mm = 1);

/// The rig posed by `weights` (Live Link Face order): neutral + Σ w · delta, #vertices × 3, mm.
Eigen::MatrixX3d posed_rig(const Rig& rig, const std::array<float, kArkitShapeCount>& weights);

}  // namespace mofrag::solve
