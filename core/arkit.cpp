#include "core/arkit.h"

#include <cctype>
#include <string>

namespace mofrag {

const std::array<std::string_view, kArkitShapeCount> kArkitShapeNames = {
    "EyeBlinkLeft",       "EyeLookDownLeft",    "EyeLookInLeft",     "EyeLookOutLeft",   "EyeLookUpLeft",
    "EyeSquintLeft",      "EyeWideLeft",        "EyeBlinkRight",     "EyeLookDownRight", "EyeLookInRight",
    "EyeLookOutRight",    "EyeLookUpRight",     "EyeSquintRight",    "EyeWideRight",     "JawForward",
    "JawLeft",            "JawRight",           "JawOpen",           "MouthClose",       "MouthFunnel",
    "MouthPucker",        "MouthLeft",          "MouthRight",        "MouthSmileLeft",   "MouthSmileRight",
    "MouthFrownLeft",     "MouthFrownRight",    "MouthDimpleLeft",   "MouthDimpleRight", "MouthStretchLeft",
    "MouthStretchRight",  "MouthRollLower",     "MouthRollUpper",    "MouthShrugLower",  "MouthShrugUpper",
    "MouthPressLeft",     "MouthPressRight",    "MouthLowerDownLeft", "MouthLowerDownRight", "MouthUpperUpLeft",
    "MouthUpperUpRight",  "BrowDownLeft",       "BrowDownRight",     "BrowInnerUp",      "BrowOuterUpLeft",
    "BrowOuterUpRight",   "CheekPuff",          "CheekSquintLeft",   "CheekSquintRight", "NoseSneerLeft",
    "NoseSneerRight",     "TongueOut",
};

const std::array<std::string_view, kLiveLinkValueCount - kArkitShapeCount> kLiveLinkAngleNames = {
    "HeadYaw", "HeadPitch", "HeadRoll", "LeftEyeYaw", "LeftEyePitch", "LeftEyeRoll", "RightEyeYaw", "RightEyePitch", "RightEyeRoll",
};

namespace {

std::string folded(std::string_view s) {
    std::string out;
    for (char c : s)
        if (std::isalnum(static_cast<unsigned char>(c))) out += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    return out;
}

}  // namespace

std::optional<int> arkit_shape_index(std::string_view name) {
    std::string n(name);
    // "eyeBlink_L" / "browDown_R": the rig's side suffix spelled out as ARKit does.
    if (n.size() > 2 && n[n.size() - 2] == '_' && (n.back() == 'L' || n.back() == 'l'))
        n = n.substr(0, n.size() - 2) + "Left";
    else if (n.size() > 2 && n[n.size() - 2] == '_' && (n.back() == 'R' || n.back() == 'r'))
        n = n.substr(0, n.size() - 2) + "Right";
    const std::string f = folded(n);
    for (int i = 0; i < kArkitShapeCount; ++i)
        if (folded(kArkitShapeNames[static_cast<size_t>(i)]) == f) return i;
    return std::nullopt;
}

std::array<float, kLiveLinkValueCount> live_link_values(const FaceWeights& w) {
    std::array<float, kLiveLinkValueCount> v{};
    for (int i = 0; i < kArkitShapeCount; ++i) v[static_cast<size_t>(i)] = w.shapes[static_cast<size_t>(i)];
    for (int k = 0; k < 3; ++k) {
        v[static_cast<size_t>(52 + k)] = static_cast<float>(w.head_ypr_rad[k]);
        v[static_cast<size_t>(55 + k)] = static_cast<float>(w.left_eye_ypr_rad[k]);
        v[static_cast<size_t>(58 + k)] = static_cast<float>(w.right_eye_ypr_rad[k]);
    }
    return v;
}

}  // namespace mofrag
