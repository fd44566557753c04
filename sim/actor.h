#pragma once
#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "core/take.h"
#include "sim/articulation.h"
#include "sim/face_rig.h"

namespace mofrag::sim {

/// Rigid head motion: slow sums of sinusoids (0.1–0.6 Hz) about a pivot in the neck.
struct HeadMotionOptions {
    double rotation_deg = 3.0;     ///< peak nod / turn / tilt amplitude, degrees
    double translation_mm = 3.0;   ///< peak sway, mm
    bool valid(std::string* why) const;
};

/// What an optical capture gets wrong, all seeded.
struct CaptureOptions {
    double noise_mm = 0.3;             ///< Gaussian noise s.d. per axis, mm
    double spike_rate = 2e-5;          ///< probability per marker-frame of a one-frame spike
    double spike_mm = 12.0;            ///< spike size (uniform in [0.5, 1] × this), mm
    double swap_rate = 2e-5;           ///< probability per marker-frame of a one-frame swap with a neighbour
    double gap_rate_hz = 0.04;         ///< occlusion gaps per second per lip / cheek marker
    int gap_min_frames = 2;
    int gap_max_frames = 40;
    double turn_gap_gain = 2.0;        ///< gap rate × (1 + gain · |yaw| / rotation amplitude)
    bool valid(std::string* why) const;
};

/// Options of the simulated actor.
struct ActorOptions {
    double rate_hz = 120;           ///< capture frame rate, Hz
    HeadMotionOptions head;
    CaptureOptions capture;
    ArticulationOptions articulation;
    bool valid(std::string* why) const;
};

/// One injected imperfection, for tests and for evaluation of cleaning.
struct Imperfection {
    enum class Kind { Spike, Swap, Gap };
    Kind kind = Kind::Spike;
    int marker = 0;          ///< row in the layout
    int other = -1;          ///< Swap: the neighbour swapped with
    std::int64_t frame = 0;  ///< first frame (0-based)
    int frames = 1;          ///< length in frames
};

/// A generated take and its ground truth.
struct SimTake {
    std::string sentence;
    ActorStyle style;
    /// What the capture recorded: capture space, with head motion, noise, spikes, swaps and
    /// gaps; carries the audio, phones and words.
    Take capture;
    /// Ground truth: clean markers in head space (no head motion, no noise, no gaps); the
    /// same audio, phones and words.
    Take truth;
    /// #frames × articulation_channels().size(): ARKit weights per frame (truth).
    Eigen::MatrixXd weights;
    /// Per frame the rigid head pose: head space → capture space (truth).
    std::vector<Eigen::Matrix4d> head_pose;
    std::vector<Imperfection> imperfections;
};

/// Generates the motion of a take for an utterance already spoken (Festival phones, words,
/// audio, spoken with style.duration_stretch). Pure and thread-safe: different takes may be
/// generated in parallel. Deterministic for (rig, utterance, style, options).
SimTake perform(const FaceRig& rig, const std::string& sentence, const std::vector<PhoneSegment>& phones,
                const std::vector<WordSegment>& words, const Audio& audio, const ActorStyle& style,
                const ActorOptions& options = {});

/// Speaks `sentence` with Festival at the style's rate and performs it.
/// Throws mofrag::Error if Festival cannot speak it.
SimTake perform_sentence(const FaceRig& rig, const std::string& sentence, const ActorStyle& style,
                         const ActorOptions& options = {});

/// Mapping of articulation channels to rig shapes: for each shape of the rig, the channel
/// driving it (exact name; "NAME_L"/"NAME_R" shapes take channel "NAME"; a channel
/// "NAME_L"/"NAME_R" drives a rig shape "NAME" at half weight each), or -1.
/// Returns #shapes × #channels gains.
Eigen::MatrixXd channel_to_shape_matrix(const FaceRig& rig);

}  // namespace mofrag::sim
