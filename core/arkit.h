#pragma once
// The 52 ARKit blendshapes in the order Live Link Face sends and records them (Unreal's
// EARFaceBlendShape), and one frame of a puppet's face: shape weights and head and eye angles.
// Shared by the solver that makes the weights and the outputs that send or write them.
#include <array>
#include <cstdint>
#include <optional>
#include <string_view>

#include <Eigen/Core>

namespace mofrag {

constexpr int kArkitShapeCount = 52;
/// Live Link Face's 61 values per frame: the 52 shapes, then head yaw, pitch, roll and each
/// eye's yaw, pitch, roll (left, then right).
constexpr int kLiveLinkValueCount = 61;

/// Live Link Face's names, in its order ("EyeBlinkLeft", …, "TongueOut").
extern const std::array<std::string_view, kArkitShapeCount> kArkitShapeNames;
/// The names of values 52..60 ("HeadYaw", "HeadPitch", "HeadRoll", "LeftEyeYaw", …, "RightEyeRoll").
extern const std::array<std::string_view, kLiveLinkValueCount - kArkitShapeCount> kLiveLinkAngleNames;

/// Index (0..51) of an ARKit shape named as Live Link Face ("EyeBlinkLeft"), as ARKit
/// ("eyeBlinkLeft") or with the _L/_R suffixes many rigs use ("eyeBlink_L", "browDown_R");
/// case-insensitive. std::nullopt for any other name.
std::optional<int> arkit_shape_index(std::string_view name);

/// One frame of a puppet: what a solver gives and what Live Link, OSC, CSV and glTF carry.
struct FaceWeights {
    std::int64_t frame = 0;                 ///< frame number of the source
    double time_s = 0;                      ///< time of the frame on the source's clock, s
    std::array<float, kArkitShapeCount> shapes{};  ///< weights in [0, 1], Live Link Face order
    /// Head rotation as yaw, pitch, roll (radians; yaw about the head's up axis, pitch about
    /// its left-right axis, roll about its front axis), relative to the rest pose.
    Eigen::Vector3d head_ypr_rad = Eigen::Vector3d::Zero();
    Eigen::Vector3d head_translation_mm = Eigen::Vector3d::Zero();  ///< head position relative to rest, mm
    Eigen::Vector3d left_eye_ypr_rad = Eigen::Vector3d::Zero();
    Eigen::Vector3d right_eye_ypr_rad = Eigen::Vector3d::Zero();
    bool valid = true;                      ///< false where the source had no usable frame
};

/// The 61 Live Link Face values of a frame, in the app's order.
std::array<float, kLiveLinkValueCount> live_link_values(const FaceWeights& w);

}  // namespace mofrag
