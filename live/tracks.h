#pragma once
// What `render` draws, as state tracks (core/view_state.h): a take through the live path
// (every frame through the cleaning chain, the face deformed at the rendered instants), or a
// point cache of deformed meshes shown as it is; and the inputs of a render job.
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "core/view_state.h"
#include "live/engine.h"
#include "live/sinks.h"
#include "live/sources.h"
#include "replay/frame_range.h"

namespace mofrag::live {

/// A take through the engine: state_at(t) processes every frame up to row ⌊t · rate⌋.
class TakeTrack final : public StateTrack {
public:
    /// Throws UsageError for a take without frames.
    TakeTrack(Take take, const EngineOptions& options, std::shared_ptr<const deform::FaceBinding> face,
              std::string* note = nullptr);
    std::shared_ptr<const ViewState> state_at(double t_s) override;
    double duration_s() const override { return duration_s_; }
    bool has_face() const override { return engine_->face() != nullptr; }
    double rate_hz() const { return rate_hz_; }

private:
    ManualClock clock_;
    TakeSource source_;  // unpaced: stamps frames as every source does
    double rate_hz_ = 60, duration_s_ = 0;
    std::unique_ptr<Engine> engine_;
    std::unique_ptr<ViewSink> view_;
    std::shared_ptr<const ViewState> last_;
};

/// Deformed meshes shown as they are (no markers, no deformer).
class PointCacheTrack final : public StateTrack {
public:
    /// `pc2`: frames of `mesh_obj`'s vertices at `rate_hz`. Throws UsageError when the vertex
    /// counts differ or it has no frames, IoError / FormatError for bad files.
    PointCacheTrack(const std::filesystem::path& pc2, const std::filesystem::path& mesh_obj, double rate_hz);
    std::shared_ptr<const ViewState> state_at(double t_s) override;
    double duration_s() const override { return static_cast<double>(frames_.size()) / rate_hz_; }
    bool has_face() const override { return true; }
    bool mesh_only() const override { return true; }
    double rate_hz() const { return rate_hz_; }
    void set_rate_hz(double r) { rate_hz_ = r; }
    std::int64_t frame_count() const { return static_cast<std::int64_t>(frames_.size()); }

private:
    std::shared_ptr<const Mesh> mesh_;
    std::vector<std::shared_ptr<const Eigen::MatrixX3f>> frames_;
    double rate_hz_ = 60;
};

/// What to render: inputs by path, the face options, and the engine's settings.
struct RenderRequest {
    std::filesystem::path input;                  ///< take, synthesis folder, or .pc2 (with mesh)
    std::optional<std::filesystem::path> side;    ///< second input (side by side)
    std::string rig = "procedural";
    std::optional<std::filesystem::path> mesh, layout;
    std::optional<std::filesystem::path> binding; ///< BINDING.json (instead of rig / mesh + layout)
    std::optional<std::filesystem::path> audio;   ///< overrides the input's own
    double pc2_rate_hz = 0;                       ///< 0: spread over the audio, else 60 Hz
    replay::FrameRange frames;                    ///< frame numbers of the take(s) rendered; whole = all
    EngineOptions engine;
};

/// The tracks and the audio of a render job. A take's embedded audio is written to a
/// temporary WAV, removed with this object.
struct RenderInputs {
    std::unique_ptr<StateTrack> main, side;
    std::optional<std::filesystem::path> audio;   ///< WAV to mux
    double audio_s = 0;
    double input_rate_hz = 0;                     ///< the main input's frame rate
    std::string note;                             ///< why the main input is markers only ("" if not)
    std::filesystem::path temp_wav;
    RenderInputs() = default;
    RenderInputs(RenderInputs&&) = default;
    RenderInputs& operator=(RenderInputs&&) = default;
    ~RenderInputs();
};

/// Loads the inputs of a render. Throws UsageError / IoError / FormatError.
RenderInputs prepare_render(const RenderRequest& request);

}  // namespace mofrag::live
