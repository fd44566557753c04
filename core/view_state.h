#pragma once
// What a monitor draws for one instant, published by the live engine (live/) and drawn by
// the viewer (viewer/); plain core types so that neither side depends on the other.
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "core/marker_frame.h"
#include "core/marker_layout.h"
#include "core/mesh.h"

namespace mofrag {

/// Health of the source feeding the viewer (live feed or replay), as shown in the panels.
struct FeedStats {
    std::string source;            ///< one-line description ("feed 127.0.0.1:801", "take.c3d")
    bool live = false;             ///< true for a network feed
    bool connected = true;         ///< false while a live feed is down (reconnecting)
    double rate_hz = 0;            ///< measured frame rate over the last second, Hz
    double nominal_rate_hz = 0;    ///< rate announced by the source, Hz (0 if unknown)
    double latency_ms = 0;         ///< receive → view-state latency, mean over the last second, ms
    double latency_max_ms = 0;     ///< maximum of the same window, ms
    std::int64_t received = 0;     ///< frames received since start
    std::int64_t dropped = 0;      ///< frames lost (gaps in frame numbers) since start
    std::int64_t reconnects = 0;   ///< times a live feed came back after a drop
};

/// A recording session's state for the monitor's session panel (session/ fills it, the
/// viewer draws it).
struct SessionView {
    int prompt = 0;                ///< 0-based index of the current prompt (-1: none left)
    int prompts = 0;
    std::string text;              ///< the current prompt
    int takes = 0;                 ///< takes of the current prompt so far
    int recorded = 0, skipped = 0; ///< prompts recorded / skipped
    bool recording = false;
    double take_s = 0;             ///< seconds into the take being recorded
    int marks = 0;                 ///< marks in the take being recorded
    bool vad = false;              ///< takes start and stop by voice activity
    bool finished = false;         ///< every prompt recorded or skipped, or the session ended
    std::string corpus;            ///< folder the takes go to
    std::vector<std::string> log;  ///< the newest lines (takes written, labels, warnings), oldest first
};

/// Everything the viewer draws for one instant. Immutable once published: the producer
/// builds a new one per frame and hands it over as std::shared_ptr<const ViewState>.
/// All positions are in one display space (mm); the producer decides which (capture space
/// for raw takes, head or mesh space once stabilised / deformed). The mesh and the control
/// surface may instead stay in mesh space with `mesh_pose` placing them (markers, head pose
/// and control triangulation are always display space).
struct ViewState {
    std::int64_t frame_index = 0;   ///< source frame number
    double time_s = 0;              ///< source time of this frame, s

    /// Face mesh topology (F) and its rest positions (V); may be null (markers only).
    std::shared_ptr<const Mesh> mesh;
    /// Current vertex positions, #vertices × 3, mm; null = draw mesh->V.
    std::shared_ptr<const Eigen::MatrixX3f> V;

    /// Marker names, groups and control triangulation; may be null.
    std::shared_ptr<const MarkerLayout> layout;
    /// #markers × 3 display positions, mm. For occluded samples this is the last known
    /// position (or the rest position) so that the marker can be drawn hollow where it was.
    Positions markers;
    std::vector<SampleState> state;  ///< #markers

    /// Control triangulation (#triangles × 3 rows of `markers`) to draw when the layout has
    /// none of its own (e.g. the deformer's Delaunay triangulation); may be null.
    std::shared_ptr<const Eigen::MatrixX3i> control_triangles;
    /// Bézier control surface: per cubic sub-patch its 10 × 3 control points (mm, in the
    /// mesh's space: display space, or mesh space when mesh_pose is set; rows
    /// b300,b210,b201,b120,b111,b102,b030,b021,b012,b003 by barycentric exponents of the
    /// sub-patch corners); may be null or empty.
    std::shared_ptr<const std::vector<Eigen::Matrix<float, 10, 3>>> surface;

    /// Head frame (head space → display space), if a rigid solve exists for this frame.
    std::optional<Eigen::Isometry3d> head_pose;
    /// Mesh space → display space, applied to V (or mesh->V) and to `surface`; none = identity.
    std::optional<Eigen::Isometry3d> mesh_pose;
    /// Display-space up (a direction) when the producer knows it: capture space of takes and
    /// feeds is Z-up; none = unknown (the viewer reads it from the scene's shape).
    std::optional<Eigen::Vector3d> up;

    FeedStats feed;
    std::vector<float> occlusion_pct;  ///< #markers, % of frames occluded so far (0..100); may be empty
    std::vector<float> innovation;     ///< #markers, filter innovation this frame (Mahalanobis, σ); may be empty
    double rigid_residual_mm = 0;      ///< RMS residual of the rigid head fit this frame, mm (0 = none)

    std::int64_t frame_count = 0;      ///< frames in the source (0 for a live feed): enables the timeline
    std::int64_t position = 0;         ///< row of this frame in the source (0-based), for the timeline
    double rate_hz = 0;                ///< nominal frame rate, Hz
    bool playing = true;
    double speed = 1;

    bool recording = false;            ///< a take is being written
    std::string record_path;           ///< file being (or last) written; empty if none
    std::int64_t recorded_frames = 0;

    std::string status;                ///< one-line status message (errors, reconnects), may be empty
    std::string audio;                 ///< one-line audio status for the panel ("" = the source has no audio)
    std::shared_ptr<const SessionView> session;  ///< a recording session's panel; null = none

    int marker_count() const { return static_cast<int>(markers.rows()); }
};

/// Commands from the viewer's controls to whatever produces the view states. Called on the
/// UI thread; implementations must return quickly (set a flag, never block on I/O).
class ViewController {
public:
    virtual ~ViewController() = default;
    virtual void set_playing(bool playing) { (void)playing; }
    /// Moves `frames` frames forward (negative: back) and pauses.
    virtual void step(int frames) { (void)frames; }
    virtual void set_speed(double speed) { (void)speed; }
    /// Jumps to row `position` of the source (0-based).
    virtual void seek(std::int64_t position) { (void)position; }
    /// Starts or stops recording the incoming frames to a take file.
    virtual void set_recording(bool on) { (void)on; }
    /// A recording session's command from the session panel: "" (start / stop), "r" retake,
    /// "s" skip, "n" next, "a" accept, "m" mark, "q" quit.
    virtual void session_command(const std::string& command) { (void)command; }
};

/// A sequence of states to render at given times (a take through the live path, a point
/// cache). Implemented by live/, drawn by viewer/.
class StateTrack {
public:
    virtual ~StateTrack() = default;
    /// The state shown at source time t_s (clamped to the track). Called with rising times.
    virtual std::shared_ptr<const ViewState> state_at(double t_s) = 0;
    /// Seconds covered.
    virtual double duration_s() const = 0;
    /// True when the track draws a face (a point cache or a driven mesh).
    virtual bool has_face() const = 0;
    /// True for a point cache: a mesh and nothing else.
    virtual bool mesh_only() const { return false; }
};

}  // namespace mofrag
