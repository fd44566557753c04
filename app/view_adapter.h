#pragma once
// Glue between the pipeline / feed / take / synthesis outputs and the viewer's ViewState.
// The viewer library draws core types only; this is where capture, deform and sim meet it.
#include <Eigen/Geometry>
#include <atomic>
#include <filesystem>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "core/take.h"
#include "deform/deformer.h"
#include "sim/face_rig.h"
#include "viewer/view_state.h"

namespace mofrag::capture {
class Recorder;
}
namespace mofrag::viewer {
class AudioPlayer;
}

namespace mofrag::app {

/// Drives a face rig's mesh from markers of another layout (matched by name): fits the rig's
/// jig (mesh → capture) to the visible jig markers, deforms the face in mesh space, and
/// returns the mesh in capture space so it follows the head.
class FaceDriver {
public:
    /// std::nullopt (and *why) if fewer than 3 of the rig's face markers are in `layout`.
    static std::unique_ptr<FaceDriver> make(const sim::FaceRig& rig, const MarkerLayout& layout,
                                            deform::Method method, std::string* why);
    /// P: #layout markers × 3, mm, capture space. V_out: #vertices × 3, mm, capture space.
    /// pose: mesh → capture used for this frame (the last good one when the jig is hidden).
    void drive(const Positions& P, const std::vector<SampleState>& state, Eigen::MatrixX3f& V_out,
               Eigen::Isometry3d& pose) noexcept;
    std::shared_ptr<const Mesh> mesh() const { return mesh_; }
    int matched_markers() const { return matched_; }
    /// The deformer's control triangulation in rows of the driving layout (triangles with a
    /// corner the layout lacks are left out); null for deformers without one.
    std::shared_ptr<const Eigen::MatrixX3i> control_triangles() const { return triangles_; }
    /// The control surface of the last drive() in capture space (the pose of that frame);
    /// null for deformers without one.
    std::shared_ptr<const std::vector<Eigen::Matrix<float, 10, 3>>> control_surface() const;

private:
    std::shared_ptr<const Mesh> mesh_;
    std::unique_ptr<deform::Deformer> deformer_;
    std::shared_ptr<const Eigen::MatrixX3i> triangles_;
    std::vector<int> face_rows_;   // per deformer marker: row in the driving layout (-1 absent)
    Positions face_rest_;          // deformer markers at rest, mesh space
    std::vector<int> jig_rows_;    // per rig jig marker: row in the driving layout (-1 absent)
    Positions jig_rest_;           // mesh space
    Eigen::Isometry3d pose_ = Eigen::Isometry3d::Identity();
    Positions face_P_;
    std::vector<SampleState> face_state_;
    Eigen::MatrixX3d V_;
    Eigen::Matrix3Xd a_, b_;
    std::vector<double> w_;
    int matched_ = 0;
};

/// Builds ViewStates from marker frames of one layout (display space = capture space):
/// occluded markers are drawn at their last known place, occlusion percentages accumulate.
class ViewStateBuilder {
public:
    ViewStateBuilder(const MarkerLayout& layout, FaceDriver* face);
    /// A fresh state for `frame` (rows follow the layout; a larger frame is cut to it).
    std::shared_ptr<viewer::ViewState> build(const MarkerFrame& frame);
    void reset_statistics();

private:
    std::shared_ptr<const MarkerLayout> layout_;
    FaceDriver* face_;
    Positions last_;
    std::vector<bool> seen_;
    std::vector<std::int64_t> occluded_;
    std::int64_t frames_ = 0;
    Eigen::MatrixX3f V_scratch_;
};

/// Deformed mesh frames to show as they are (no markers, no deformer).
struct PointCache {
    std::shared_ptr<const Mesh> mesh;  ///< topology and rest positions
    std::vector<std::shared_ptr<const Eigen::MatrixX3f>> frames;  ///< per frame #vertices × 3, mm
    double rate_hz = 60;               ///< frames per second
    double duration_s() const { return static_cast<double>(frames.size()) / rate_hz; }
};

/// A take (or a point cache) to show or render, with the audio that belongs to it.
struct ViewInput {
    Take take;                                 ///< empty for a point cache
    std::optional<PointCache> cache;           ///< set for a .pc2 input
    std::string source;                        ///< for the panels and messages
    std::optional<std::filesystem::path> audio;  ///< WAV beside the take / in the folder
    /// Seconds covered: the take's, or the point cache's.
    double duration_s() const { return cache ? cache->duration_s() : take.duration_s(); }
    bool empty() const { return cache ? cache->frames.empty() : take.frames.empty(); }
};

/// Reads INPUT: a take file (.c3d, .trc) or a synthesis output folder (its take file and
/// WAV). Throws IoError / FormatError / UsageError.
ViewInput load_view_input(const std::filesystem::path& input);

/// Reads a PC2 point cache of `mesh_obj`'s vertices (e.g. written by `mofrag deform`) shown
/// at `rate_hz` frames per second; a WAV beside the cache (same stem) becomes its audio.
/// Throws UsageError when the vertex counts differ, IoError / FormatError for bad files.
ViewInput load_point_cache(const std::filesystem::path& pc2, const std::filesystem::path& mesh_obj, double rate_hz);

/// The face for a take: `rig` "procedural" / a rig folder (with optional layout JSON),
/// `mesh` + `layout` for a bare OBJ with a layout, or "none". Returns null (and a note in
/// *note) when the take's markers do not drive that face.
std::unique_ptr<FaceDriver> face_for(const MarkerLayout& take_layout, const std::string& rig,
                                     const std::optional<std::filesystem::path>& mesh,
                                     const std::optional<std::filesystem::path>& layout,
                                     deform::Method method, std::string* note);

/// Where `mofrag view` / `render` put recordings: "DIR/view_YYYYmmdd_HHMMSS.c3d".
std::filesystem::path recording_path(const std::filesystem::path& dir);

/// Records frames to C3D when switched on (thread-safe switch; append from one thread).
class RecordSwitch {
public:
    RecordSwitch(std::filesystem::path dir, std::optional<std::filesystem::path> fixed_path);
    ~RecordSwitch();
    void request(bool on) { requested_.store(on); }
    /// Call on the producer thread per frame: opens / closes as requested, appends.
    void on_frame(const MarkerFrame& raw, const MarkerLayout& layout, double rate_hz);
    /// Closes the file if open (producer thread or after it stopped).
    void close();
    bool recording() const { return open_; }
    const std::string& path() const { return path_; }
    std::int64_t frames() const { return frames_; }

private:
    std::filesystem::path dir_;
    std::optional<std::filesystem::path> fixed_;
    std::atomic<bool> requested_{false};
    std::unique_ptr<capture::Recorder> recorder_;
    bool open_ = false;
    std::string path_;
    std::int64_t frames_ = 0;
};

/// Plays a Take into a publish callback at its rate × speed on its own thread, with the
/// viewer's play / pause / step / seek / speed / record commands. With an audio player the
/// timeline follows its clock (row = clock s × rate) and the commands move the audio too.
class TakePlayer final : public viewer::ViewController {
public:
    using Publish = std::function<void(std::shared_ptr<const viewer::ViewState>)>;
    TakePlayer(Take take, std::string source, std::unique_ptr<FaceDriver> face, Publish publish,
               std::filesystem::path record_dir, std::optional<std::filesystem::path> record_path,
               bool loop = true);
    ~TakePlayer() override;
    /// Before start(): the audio that plays with the take (source second 0 = row 0; may be
    /// null: silent) and the line the panel shows about it. Not owned; must outlive stop().
    void set_audio(viewer::AudioPlayer* audio, std::string panel_line) {
        audio_ = audio;
        audio_line_ = std::move(panel_line);
    }
    void start();
    void stop();
    void set_playing(bool playing) override { playing_.store(playing); }
    void step(int frames) override;
    void set_speed(double speed) override;
    void seek(std::int64_t position) override;
    void set_recording(bool on) override { record_.request(on); }
    /// Path of the last recording ("" if none).
    std::string recorded_path() const;

private:
    void run();
    Take take_;
    std::string source_;
    std::unique_ptr<FaceDriver> face_;
    Publish publish_;
    RecordSwitch record_;
    bool loop_;
    viewer::AudioPlayer* audio_ = nullptr;
    std::string audio_line_;
    std::atomic<bool> stop_{false}, playing_{true};
    std::atomic<double> speed_{1.0};
    std::atomic<std::int64_t> seek_to_{-1};
    std::atomic<int> step_{0};
    std::thread thread_;
    mutable std::mutex path_mutex_;
    std::string recorded_;
    std::shared_ptr<const viewer::ViewState> last_;
};

/// Feed → online pipeline → face → view states, on its own thread: every frame goes
/// through the pipeline; the face is deformed and a state published at most `max_publish_hz`.
class FeedRunner final : public viewer::ViewController {
public:
    using Publish = std::function<void(std::shared_ptr<const viewer::ViewState>)>;
    struct Options {
        std::string host = "127.0.0.1";
        int port = 801;
        std::string rig = "procedural";  ///< rig spec for the face ("none": markers only)
        deform::Method method = deform::Method::Bids;
        double max_publish_hz = 60;   ///< the UI aims at 60 fps: deforming faster is wasted
        std::filesystem::path record_dir = ".";
        std::optional<std::filesystem::path> record_path;
    };
    FeedRunner(Options options, Publish publish);
    ~FeedRunner() override;
    /// Connects in the background and starts the pipeline thread.
    void start();
    void stop();
    void set_recording(bool on) override { record_.request(on); }
    std::string recorded_path() const;
    /// Latency receive → published state (ms) of every published state so far.
    std::vector<double> latencies_ms() const;
    std::int64_t frames_processed() const { return processed_.load(); }
    /// Mean time to build one published state (face deformation included), ms.
    double mean_build_ms() const {
        return builds_.load() > 0 ? 1e-3 * static_cast<double>(build_us_.load()) / static_cast<double>(builds_.load()) : 0;
    }

private:
    void run();
    Options options_;
    Publish publish_;
    RecordSwitch record_;
    std::atomic<bool> stop_{false};
    std::atomic<std::int64_t> processed_{0};
    std::atomic<std::int64_t> build_us_{0}, builds_{0};
    std::thread thread_;
    mutable std::mutex mutex_;
    std::string recorded_;
    std::vector<double> latencies_;
};

}  // namespace mofrag::app
