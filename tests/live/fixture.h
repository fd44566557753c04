#pragma once
// Takes with known ground truth for the live-path tests: the procedural rig's markers moved
// by known expressions and a known rigid head motion in a Z-up, millimetre world frame about
// a metre from the origin, with occlusions at known frames.
#include <Eigen/Geometry>
#include <cmath>
#include <vector>

#include "core/take.h"
#include "live/faces.h"
#include "sim/face_rig.h"

namespace mofrag::test {

/// The procedural rig and its face binding, built once per test executable.
inline const sim::FaceRig& rig() {
    static const sim::FaceRig r = sim::procedural_rig();
    return r;
}
inline std::shared_ptr<const deform::FaceBinding> face() {
    static const auto f = std::make_shared<const deform::FaceBinding>(live::rig_binding(rig()));
    return f;
}

struct RigTake {
    Take take;                                 ///< capture space
    std::vector<Eigen::Isometry3d> pose;       ///< per frame: mesh (head) space → capture space
    std::vector<Eigen::VectorXd> weights;      ///< per frame: the rig's shape weights
};

/// The capture-space pose of frame k: mesh Y-up → world Z-up, 1.2 m from the origin, and a
/// slow nod / turn of a few degrees with a little sway.
inline Eigen::Isometry3d head_pose_at(int k, double rate_hz) {
    const double t = k / rate_hz;
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.translate(Eigen::Vector3d(1200, -800, 1500) + Eigen::Vector3d(3 * std::sin(1.3 * t), 2 * std::sin(0.7 * t), 0));
    T.rotate(Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitX()));  // Y-up → Z-up
    T.rotate(Eigen::AngleAxisd(0.06 * std::sin(1.1 * t), Eigen::Vector3d::UnitY()));
    T.rotate(Eigen::AngleAxisd(0.04 * std::sin(0.9 * t + 1), Eigen::Vector3d::UnitX()));
    return T;
}

/// `frames` frames at `rate_hz` of `rig` speaking "jawOpen" and smiling, with head motion;
/// with `occlusions`, marker 5 is hidden in frames 40–59 and the first jig marker in 80–89.
inline RigTake rig_take(const sim::FaceRig& rig, int frames = 240, double rate_hz = 120, bool occlusions = true) {
    RigTake r;
    r.take.layout = rig.layout;
    r.take.rate_hz = rate_hz;
    r.take.first_frame = 1;
    const int jig0 = rig.layout.indices_in(MarkerGroup::Jig).empty() ? -1 : rig.layout.indices_in(MarkerGroup::Jig)[0];
    Positions P;
    for (int k = 0; k < frames; ++k) {
        const double t = k / rate_hz;
        sim::ArkitWeights aw{{"jawOpen", 0.35 + 0.3 * std::sin(5 * t)}};
        if (rig.shape_index("mouthSmile_L")) aw["mouthSmile_L"] = 0.3 + 0.3 * std::sin(3 * t);
        const Eigen::VectorXd w = sim::weight_vector(rig, aw);
        sim::marker_positions(rig, w, P);
        const Eigen::Isometry3d T = head_pose_at(k, rate_hz);
        MarkerFrame f(rig.layout.size());
        f.index = r.take.first_frame + k;
        f.source_time_s = t;
        f.receive_time_s = t;
        for (int i = 0; i < P.rows(); ++i) {
            const bool hidden = occlusions && ((i == 5 && k >= 40 && k < 60) || (i == jig0 && k >= 80 && k < 90));
            if (hidden) f.set(i, Eigen::Vector3d::Zero(), SampleState::Occluded);
            else f.set(i, T * Eigen::Vector3d(P.row(i).transpose()));
        }
        r.take.frames.push_back(std::move(f));
        r.pose.push_back(T);
        r.weights.push_back(w);
    }
    return r;
}

}  // namespace mofrag::test
