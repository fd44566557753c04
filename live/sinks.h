#pragma once
// Sinks of the live path: the C3D recorder (crash-safe, switchable while running), the PC2
// writer of the deformed face, and the published state a monitor draws.
#include <atomic>
#include <deque>
#include <filesystem>
#include <functional>
#include <iosfwd>
#include <memory>
#include <mutex>
#include <optional>
#include <string>

#include "capture/first_frame_time.h"
#include "core/view_state.h"
#include "live/engine.h"
#include "live/stats.h"

namespace mofrag::capture {
class Recorder;
}
namespace mofrag::replay {
class Pc2Writer;
}

namespace mofrag::live {

/// Where a monitor puts recordings: "DIR/view_YYYYmmdd_HHMMSS.c3d" (a suffix if it exists).
std::filesystem::path recording_path(const std::filesystem::path& dir);

/// Records the raw frames (as received, capture space) to C3D while switched on. The switch
/// may be flipped from any thread; a file is opened on the first frame after it goes on and
/// closed when it goes off. A write error stops the recording and is kept in error().
/// A recording the sink wrote, as told to RecordHooks::stopped.
struct RecordedTake {
    std::filesystem::path path;         ///< the C3D file
    std::int64_t first_frame = 1;       ///< its first frame number
    std::int64_t frames = 0;            ///< frames in it (0: nothing was kept)
    double rate_hz = 0;                 ///< its rate, Hz
    /// When its first frame happened on the feed's receive clock, s (capture::FirstFrameTime).
    double first_frame_time_s = 0;
    std::string error;                  ///< why the recording stopped early ("" if it did not)
};

/// What a companion recording (the reference video beside the take) is told, on the thread
/// that runs the engine. A hook that throws stops nothing: what it says becomes error().
struct RecordHooks {
    /// A recording of `path` starts, at its first frame (before the frame is written).
    std::function<void(const std::filesystem::path& path)> started;
    /// It ended and the file is closed.
    std::function<void(const RecordedTake& take)> stopped;
};

class RecordSink final : public Sink {
public:
    /// Files go to `dir` (recording_path) or, when given, always to `fixed_path`.
    RecordSink(std::filesystem::path dir, std::optional<std::filesystem::path> fixed_path = std::nullopt,
               bool on = false, RecordHooks hooks = {});
    ~RecordSink() override;
    void request(bool on) { requested_.store(on); }
    /// A mark in the recording at the next frame (any thread): a C3D event "Mark" in the file.
    /// Ignored while not recording.
    void request_mark() { marks_requested_.fetch_add(1); }
    /// Marks written into the current (or last) recording.
    std::int64_t marks() const { return marks_.load(); }
    void begin(const Engine& engine) override;
    void frame(const EngineFrame& f) noexcept override;
    void end() override;
    bool recording() const { return open_.load(); }
    /// The file being (or last) written; "" if none.
    std::string path() const;
    std::int64_t frames() const { return frames_.load(); }
    std::string error() const;

private:
    void close() noexcept;
    std::filesystem::path dir_;
    std::optional<std::filesystem::path> fixed_;
    std::atomic<bool> requested_{false}, open_{false};
    std::unique_ptr<capture::Recorder> recorder_;
    RecordHooks hooks_;
    capture::FirstFrameTime first_frame_time_;
    const MarkerLayout* layout_ = nullptr;
    double rate_hz_ = 60;
    std::atomic<std::int64_t> frames_{0};
    std::atomic<int> marks_requested_{0};
    std::atomic<std::int64_t> marks_{0};
    mutable std::mutex mutex_;  // path_, error_
    std::string path_, error_;
};

/// Units and head motion of a point cache. The head motion of frame k is the head's move since
/// the first frame, in mesh space: H_k = P_0⁻¹ · P_k (P = EngineFrame::mesh_pose); identity
/// without a head pose.
struct Pc2Output {
    double mm_per_unit = 1;            ///< mm per unit of the file (1 mm, 10 cm, 1000 m): positions ÷ it
    bool with_head = false;            ///< write H_k · V (the face moving with the head) instead of V
    /// If set, a CSV beside the cache: per frame `sample,frame,qx,qy,qz,qw,tx,ty,tz`, H_k as a unit
    /// quaternion and a translation in the file's units.
    std::filesystem::path head_csv;
};

/// Writes the face of every frame to a PC2 point cache (mesh space; mm unless `output` says).
class Pc2Sink final : public Sink {
public:
    /// start_frame, sample_rate: the PC2 header's (a frame number and frames per sample).
    explicit Pc2Sink(std::filesystem::path path, float start_frame = 0, float sample_rate = 1, Pc2Output output = {});
    ~Pc2Sink() override;
    /// Throws UsageError without a face, IoError when the file cannot be created.
    void begin(const Engine& engine) override;
    bool needs_face(const EngineFrame&) const noexcept override { return true; }
    void frame(const EngineFrame& f) noexcept override;
    /// Closes the file; throws IoError if any frame could not be written.
    void end() override;
    std::int64_t frames() const { return frames_; }

private:
    std::filesystem::path path_;
    float start_frame_ = 0, sample_rate_ = 1;
    std::unique_ptr<replay::Pc2Writer> writer_;
    std::int64_t frames_ = 0, failed_ = 0;
    std::string error_;
    Pc2Output output_;
    Eigen::MatrixX3d scaled_;               // one frame in the file's units, sized at begin()
    std::optional<Eigen::Isometry3d> first_pose_;
    std::unique_ptr<std::ofstream> head_;
};

/// Builds the states a monitor draws and hands them to `publish` at most `max_hz` times a
/// second (engine clock; 0 = every frame; negative = only after force_next()). Markers are shown in capture space (filtered; occluded ones at their
/// last known place, hollow), the face in mesh space with mesh_pose = the head pose.
/// Publishing allocates one immutable snapshot per published state (not per frame).
class ViewSink final : public Sink {
public:
    using Publish = std::function<void(std::shared_ptr<const ViewState>)>;
    /// Fills in what the engine does not know (source health, playback, recording) just
    /// before a state is published, on the producer thread.
    using Decorate = std::function<void(ViewState&)>;
    ViewSink(Publish publish, double max_hz = 60, Decorate decorate = {});
    void begin(const Engine& engine) override;
    bool needs_face(const EngineFrame& f) const noexcept override;
    void frame(const EngineFrame& f) noexcept override;
    /// Publishes the next frame whatever the rate (after a seek or a step).
    void force_next() { force_ = true; }
    void reset_statistics() noexcept;
    /// The last published state (producer thread).
    std::shared_ptr<const ViewState> last() const { return last_; }
    /// Mean time to build one published state (face deformation included), ms.
    double mean_build_ms() const { return builds_ > 0 ? 1e3 * build_s_ / static_cast<double>(builds_) : 0; }
    std::int64_t published() const { return builds_; }
    /// Receive → published latency of every published state received at or after
    /// count_latency_from() (frames queued while the face was set up measure the set-up).
    LatencySummary latency() const { return summarize(latency_); }
    void count_latency_from(double t_s) { latency_from_s_ = t_s; }

private:
    std::shared_ptr<ViewState> build(const EngineFrame& f);
    Publish publish_;
    double max_hz_;
    Decorate decorate_;
    const Engine* engine_ = nullptr;
    std::shared_ptr<const MarkerLayout> layout_;
    std::shared_ptr<const Mesh> mesh_;
    std::shared_ptr<const Eigen::MatrixX3i> triangles_;
    Positions last_pos_;
    std::vector<std::int64_t> occluded_;
    std::int64_t frames_ = 0;
    double last_publish_ = -1e300;
    double next_due_ = -1e300;
    bool force_ = true;
    std::deque<double> latencies_;  // of the last published states, ms
    std::shared_ptr<const ViewState> last_;
    std::int64_t builds_ = 0;
    double build_s_ = 0;
    LatencyHistogram latency_;
    double latency_from_s_ = -1e300;
};

}  // namespace mofrag::live
