#pragma once
// The one live path: a frame source → the cleaning chain (clean::Pipeline, always, with its
// options) → the face (deformer driven in head space = mesh space) → sinks. A live capture,
// a replayed take, a re-served session log and a regression check all run this code.
//
// Threading: process() and run() are called on one thread (the producer); sinks are called
// synchronously on it and must copy what they keep. Per frame the engine neither allocates
// nor throws (sinks decide for themselves: the file sinks write, the view sink publishes a
// snapshot at the UI's rate).
//
// Spaces: `pipeline->raw` / `filtered` are capture space, `stabilized` head space; the face
// mesh is in mesh space, and `mesh_pose` (= the head pose) maps it into capture space. When
// the face binding knows its jig's rest positions in mesh space, the chain is seeded with
// them, so head space is mesh space; otherwise head space is the capture space of the first
// frame that shows the jig.
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <atomic>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "clean/pipeline.h"
#include "core/clock.h"
#include "core/frame_source.h"
#include "core/marker_layout.h"
#include "deform/deformer.h"
#include "deform/face_binding.h"
#include "live/face.h"

namespace mofrag::live {

/// Settings of the engine.
struct EngineOptions {
    clean::PipelineOptions pipeline;                  ///< the cleaning chain (realtime / max_frames unused)
    deform::Method method = deform::Method::Bids;     ///< the face's deformer
    deform::DeformOptions deform = one_thread();      ///< deformer set-up; one thread by default
    /// Marker groups (jig, forehead, nose, …) by name for a source that does not carry them
    /// (a Vicon feed sends names only): a layout JSON's. Without one, markers the face
    /// binding names take its groups.
    std::optional<MarkerLayout> groups;
    bool face_every_frame = true;  ///< deform every frame; false: only when a sink asks (needs_face)
    std::int64_t max_frames = 0;   ///< run(): stop after this many frames (0 = until the source ends)

    /// The live default: a monitor deforms on one thread, so the UI and the rasteriser keep
    /// the other cores (idle OpenMP workers spinning between frames halved the UI rate).
    static deform::DeformOptions one_thread() {
        deform::DeformOptions o;
        o.threads = 1;
        return o;
    }
    bool valid(std::string* why) const;
};

/// Wall time of each stage for one frame, s (engine clock; 0 on a manual clock).
struct StageTimes {
    double queue_s = 0;     ///< receive (source time stamp) → start of process()
    double pipeline_s = 0;  ///< the cleaning chain
    double face_s = 0;      ///< face (deformation), 0 when not deformed this frame
    double total_s = 0;     ///< receive → face done (before the sinks)
};

/// What the sinks see for one frame (valid during the call only).
struct EngineFrame {
    std::int64_t sequence = 0;                 ///< frames processed before this one
    const clean::PipelineFrame* pipeline = nullptr;
    /// The face mesh, #vertices × 3, mm, mesh space (as of the last deformation); null
    /// without a face.
    const Eigen::MatrixX3d* V = nullptr;
    bool face_updated = false;                 ///< the face was deformed for this frame
    /// Mesh space → capture space for this frame (the head pose; identity without one).
    Eigen::Isometry3d mesh_pose = Eigen::Isometry3d::Identity();
    StageTimes times;
};

class Engine;

/// A consumer of engine frames. begin() and end() may throw (they run outside the frame loop);
/// frame() must not.
class Sink {
public:
    virtual ~Sink() = default;
    /// Before the first frame.
    virtual void begin(const Engine& engine) { (void)engine; }
    /// True if this sink needs the face deformed for this frame (asked before frame()).
    virtual bool needs_face(const EngineFrame& frame) const noexcept {
        (void)frame;
        return false;
    }
    virtual void frame(const EngineFrame& frame) noexcept = 0;
    /// After the last frame (or when the run is stopped).
    virtual void end() {}
};

/// `layout` with the groups of the same-named markers of `known` where it has none of its
/// own (group Other).
MarkerLayout with_groups(MarkerLayout layout, const MarkerLayout& known);

/// Summary of a run().
struct RunSummary {
    std::int64_t frames = 0;      ///< frames processed
    bool stopped = false;         ///< ended by stop() rather than by the source
    double seconds = 0;           ///< engine-clock time from the first frame to the end
};

/// The engine for one source layout.
class Engine {
public:
    /// `layout`: the source's markers (frames are cut or padded to it); `rate_hz`: nominal
    /// (0 = unknown). `face` may be null (markers only). `clock` (optional, must outlive the
    /// engine) times the stages; default steady. Throws UsageError for bad options or a face
    /// that shares fewer than 3 markers with the source, mofrag::Error from the deformer.
    Engine(const MarkerLayout& layout, double rate_hz, const EngineOptions& options,
           std::shared_ptr<const deform::FaceBinding> face = nullptr, const Clock* clock = nullptr);
    ~Engine();
    Engine(const Engine&) = delete;
    Engine& operator=(const Engine&) = delete;

    /// Adds a sink (not owned; must outlive the engine's runs).
    void add_sink(Sink* sink);
    /// One frame through every stage and every sink. Never throws, never allocates.
    const EngineFrame& process(const MarkerFrame& in) noexcept;
    /// Calls begin() on every sink, pulls frames until the source ends, max_frames or stop(),
    /// then end(). Exceptions from begin()/end() propagate.
    RunSummary run(FrameSource& source);
    /// Asks run() to return after the current frame (any thread).
    void stop() { stop_.store(true); }
    /// Restarts the filters (after a seek); keeps the head-space reference and the face.
    void reset() noexcept;

    const MarkerLayout& layout() const { return layout_; }
    double rate_hz() const { return rate_hz_; }
    const EngineOptions& options() const { return options_; }
    const clean::Pipeline& pipeline() const { return *pipeline_; }
    /// The face stage, or null (markers only).
    const Face* face() const { return face_.get(); }
    const Clock& clock() const { return *clock_; }
    const EngineFrame& last() const { return frame_; }
    /// Frames cut or padded to the layout so far (see RunReport::resized_frames).
    std::int64_t resized_frames() const { return resized_; }

private:
    void seed_head_space();

    MarkerLayout layout_;
    double rate_hz_ = 0;
    EngineOptions options_;
    SteadyClock own_clock_;
    const Clock* clock_;
    std::unique_ptr<clean::Pipeline> pipeline_;
    std::unique_ptr<Face> face_;
    std::vector<Sink*> sinks_;
    MarkerFrame conformed_;   // scratch: a frame of another size cut / padded to the layout
    EngineFrame frame_;
    std::int64_t resized_ = 0;
    std::atomic<bool> stop_{false};
};

}  // namespace mofrag::live
