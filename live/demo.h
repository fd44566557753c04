#pragma once
// `mofrag demo`: the end-to-end run on the built-in data, as a list of steps — the corpus
// (`simulate`), its unit database (`corpus build`), a sentence the corpus does not contain
// (`synth`), its video (rendered by the caller, which owns the viewer) and a loopback feed
// through the live path. The first three run the mofrag binary itself, exactly as a user
// types them (each with its own log).
#include <filesystem>
#include <optional>
#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "live/tracks.h"

namespace mofrag::live {

struct DemoOptions {
    std::filesystem::path out = "out";  ///< output and cache folder
    std::string sentence;               ///< to synthesise (default: one the corpus lacks)
    double feed_seconds = 3;            ///< how long the loopback feed runs
    /// BINDING.json (`mofrag bind` on a take of the built-in actor): the face of the feed and
    /// render steps instead of the procedural rig.
    std::optional<std::filesystem::path> binding;
};

/// One step as printed and in the JSON summary.
struct DemoStep {
    explicit DemoStep(std::string n = "") : name(std::move(n)) {}
    std::string name;
    std::string status = "ok";  ///< ok | cached | skipped | failed
    std::string detail;
    double seconds = 0;
};

struct DemoReport {
    std::vector<DemoStep> steps;
    nlohmann::json extra = nlohmann::json::object();  ///< sentence, video, latency, …
    double seconds = 0;
    std::filesystem::path logs;
    bool failed() const;
};

/// Renders `request` to `video`; adds what it wrote to `extra`; returns the step's detail.
using DemoRender = std::function<std::string(const RenderRequest& request, const std::filesystem::path& video,
                                             nlohmann::json& extra)>;

/// Runs every step (a failing step is reported, the next ones still run where they can);
/// `progress` gets each step as it ends.
DemoReport run_demo(const DemoOptions& options, const DemoRender& render,
                    const std::function<void(const DemoStep&)>& progress = {});

}  // namespace mofrag::live
