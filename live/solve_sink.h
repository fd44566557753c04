#pragma once
// The blendshape solve on the live path: a sink that runs solve::Solver on every engine
// frame (head-space markers and the head pose from the cleaning chain, through the engine's
// face binding) and hands each frame's FaceWeights to a callback (a network output, a
// recorder); and `mofrag solve`, the same over a whole take, written as Live Link Face CSV or
// JSON.
#include <Eigen/Geometry>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "core/arkit.h"
#include "live/engine.h"
#include "solve/rig.h"
#include "solve/solver.h"

namespace mofrag::live {

/// Solves every frame the engine processes. Frames without a head pose (no jig seen yet)
/// are handed on with valid = false and the previous weights.
class SolveSink final : public Sink {
public:
    using Deliver = std::function<void(const FaceWeights&)>;
    /// `deliver` is called on the engine's thread for every frame (must not throw).
    SolveSink(std::shared_ptr<const solve::Rig> rig, const solve::SolverOptions& options, Deliver deliver);
    ~SolveSink() override;
    /// The rest pose head motion is measured from (head space → capture space); without one,
    /// the first frame with a pose.
    void set_rest(const Eigen::Isometry3d& rest);
    /// Builds the solver on the engine's face. Throws UsageError (no face, no jig rest in the
    /// binding: head space must be mesh space) and what solve::Solver throws.
    void begin(const Engine& engine) override;
    void frame(const EngineFrame& f) noexcept override;

    const solve::Solver* solver() const { return solver_.get(); }
    std::int64_t frames() const { return frames_; }
    std::int64_t invalid_frames() const { return invalid_; }
    /// Mean and longest wall time of one solve (the solver alone), µs.
    double mean_solve_us() const { return solved_ > 0 ? 1e6 * solve_s_ / static_cast<double>(solved_) : 0; }
    double max_solve_us() const { return 1e6 * max_solve_s_; }

private:
    std::shared_ptr<const solve::Rig> rig_;
    solve::SolverOptions options_;
    Deliver deliver_;
    std::optional<Eigen::Isometry3d> rest_;
    std::unique_ptr<solve::Solver> solver_;
    FaceWeights weights_;
    std::int64_t frames_ = 0, invalid_ = 0, solved_ = 0;
    double solve_s_ = 0, max_solve_s_ = 0;
};

/// Engine settings of a solve: raw capture-space markers stabilised on the binding's jig
/// (head space = mesh space); the face is built only to seed head space, never deformed.
EngineOptions solve_engine_options();

/// `mofrag solve`: a take (capture space) through a binding onto a rig.
struct SolveJob {
    std::filesystem::path take;      ///< TAKE.c3d / .trc, capture space
    std::filesystem::path binding;   ///< BINDING.json from `mofrag bind` (its mesh = the rig's neutral)
    std::filesystem::path rig;       ///< rig folder (solve::read_rig), in the binding's mesh units
    std::shared_ptr<const solve::Rig> loaded_rig;  ///< the rig already read (mm); then `rig` is not read
    std::filesystem::path out;       ///< W.csv (Live Link Face CSV) or W.json (solve/weights_json.h)
    solve::SolverOptions options;    ///< `axes` is taken from the binding's up axis
    /// Frames done of the total, now and then and at the end.
    std::function<void(std::int64_t done, std::int64_t total)> progress;
};

/// What solve_take did.
struct SolveSummary {
    std::int64_t frames = 0, invalid_frames = 0;
    double rate_hz = 0;
    double mean_solve_us = 0, max_solve_us = 0;   ///< the solver alone, per frame
    int markers = 0;                              ///< skin markers in the fit
    int rig_shapes = 0;                           ///< ARKit shapes the rig has
    std::vector<std::string> active;              ///< shapes solved (ARKit names), the others stay 0
    std::vector<std::string> ignored;             ///< rig files that name no ARKit shape
    std::int64_t rest_frame = 0;                  ///< take row whose head pose is the rest (the binding's neutral)
    std::vector<FaceWeights> weights;             ///< per frame, as written
};

/// Runs a SolveJob: the take through the cleaning chain (stabilised on the binding's jig,
/// head space = mesh space), the solver per frame with the head motion relative to the
/// binding's neutral frame, then the file. Throws UsageError (an --out that is not .csv or
/// .json, bad options), FormatError / IoError (take, binding, rig).
SolveSummary solve_take(const SolveJob& job);

}  // namespace mofrag::live
