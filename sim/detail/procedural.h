#pragma once
// Internals of the procedural rig shared by its sources and tests (not a stable API).
#include <Eigen/Core>
#include <vector>

#include "core/mesh.h"
#include "sim/face_rig.h"

namespace mofrag::sim {

/// Face proportions of the procedural head, mm, mesh space.
constexpr double kMouthY = -36;         ///< height of the mouth slit
constexpr double kMouthHalfWidth = 25;  ///< mouth corner |x|
constexpr double kNoseTipY = -6;
constexpr double kChinY = -80;
constexpr double kEyeX = 32, kEyeY = 28;

/// The generated head before shapes are added.
struct ProceduralHead {
    Mesh mesh;                      ///< neutral, mm, with normals
    Eigen::VectorXi side;           ///< #V: -1 above the mouth line (upper lip side), +1 below, 0 on it outside the slit
    int mouth_row = 0;              ///< grid row on the mouth line
    int columns = 0;                ///< grid columns
    std::vector<int> seam_upper;    ///< upper-lip vertices of the slit (left to right)
    std::vector<int> seam_lower;    ///< their lower-lip copies (same order, same rest position)
    FaceFrame frame;                ///< landmarks of the neutral
};

/// Generates the procedural head mesh (deterministic).
ProceduralHead procedural_head();

}  // namespace mofrag::sim
