#pragma once
// Offline runs of the live path over a whole take: the same engine, unpaced.
#include <filesystem>
#include <memory>
#include <optional>
#include <vector>

#include "core/take.h"
#include "deform/face_binding.h"
#include "live/engine.h"
#include "live/sinks.h"
#include "live/stats.h"
#include "replay/frame_range.h"

namespace mofrag::live {

/// Engine settings for markers that are already clean and in head space (a synthesis
/// output, a cleaned corpus take): no filter, no stabilisation.
EngineOptions clean_input_options();

/// Drives `face` with every frame of `take` (unpaced) and writes the mesh per frame to the
/// PC2 point cache `out` (mesh space, mm). Returns the run's statistics. Throws UsageError
/// (no face, a face the take does not drive), IoError.
RunReport write_face_pc2(const Take& take, std::shared_ptr<const deform::FaceBinding> face,
                         const std::filesystem::path& out, const EngineOptions& options = clean_input_options(),
                         const Pc2Output& output = {});

/// `mofrag deform`: a mesh driven by the raw markers of a take (no cleaning: the take is in
/// the mesh's space at its neutral frame, or retargeted onto it).
struct DeformJob {
    std::filesystem::path mesh;     ///< NEUTRAL.obj (not with `binding`)
    std::filesystem::path layout;   ///< layout JSON: the markers that drive it (not with `binding`)
    /// BINDING.json from `mofrag bind`: the mesh, the markers, the jig and the warp in one file;
    /// the take is then in capture space, stabilised on the jig (mesh, layout, neutral_frame
    /// and retarget are not used).
    std::optional<std::filesystem::path> binding;
    std::filesystem::path markers;  ///< the take
    deform::Method method = deform::Method::Bids;
    /// Frame number (as the take stores it) whose markers match the mesh at rest; none = the
    /// first frame deformed.
    std::optional<std::int64_t> neutral_frame;
    replay::FrameRange frames;      ///< the take's frames deformed (frame numbers); whole = all
    std::optional<std::filesystem::path> retarget;  ///< TARGET_POINTS.json (see README)
    std::filesystem::path out;      ///< OUT.pc2, or a folder for one OBJ per frame
    std::optional<std::filesystem::path> surface_out;  ///< control surface JSON
    std::vector<std::int64_t> surface_frames;           ///< frame numbers added to surface_out
    int threads = 0;                ///< 0: every core
    bool unfold = false;            ///< relax skin that folds over (deform::DeformOptions::unfold)
    Pc2Output pc2;                  ///< units and head motion of an OUT.pc2
};

/// What `deform` did.
struct DeformSummary {
    std::int64_t frames = 0;
    std::int64_t neutral_frame = 0;  ///< frame number of the rest pose
    int vertices = 0, markers = 0;
    std::int64_t control_triangles = 0;
    bool retargeted = false;
    std::int64_t held_samples = 0;  ///< marker samples without a position (held)
    double setup_s = 0;             ///< deformer set-up, s
    double deform_ms_per_frame = 0;
};

/// Runs a DeformJob through the engine. Throws UsageError / FormatError / IoError.
DeformSummary deform_take(const DeformJob& job);

}  // namespace mofrag::live
