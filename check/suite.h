#pragma once
// Regression suites for `mofrag check`: recorded sessions or takes replayed through the live
// path with their settings, the faults to inject, the goldens they must reproduce and the
// tolerances of the comparison. A suite is a JSON file (format in the README, "mofrag check");
// paths in it are relative to the suite file.
#include <cstdint>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "deform/deformer.h"
#include "live/engine.h"
#include "replay/frame_range.h"

namespace mofrag::check {

/// The face a case drives: a rig ("procedural", a rig folder), an OBJ bound by a layout, or a
/// binding file from `mofrag bind`.
struct FaceSpec {
    std::string rig = "none";                     ///< "none" (markers only), "procedural" or a rig folder
    std::optional<std::filesystem::path> mesh;    ///< OBJ (with `layout`), overrides rig
    std::optional<std::filesystem::path> layout;  ///< layout JSON binding markers to mesh vertices
    std::optional<std::filesystem::path> binding; ///< BINDING.json (its mesh, markers and jig); alone
    bool any() const { return mesh.has_value() || binding.has_value() || rig != "none"; }
};

/// Faults injected by the loopback server (capture::ServerOptions of the same names).
struct Faults {
    double drop_probability = 0;    ///< skip a frame with this probability (seeded: reproducible)
    double jitter_ms = 0;           ///< delay each frame by U(0, jitter) ms (timing: not reproducible)
    double disconnect_every_s = 0;  ///< close the connection this often, s (timing: not reproducible)
    std::uint64_t seed = 1;
    /// True when the outputs depend on wall time (jitter at realtime only delays; a
    /// disconnect loses whatever was in flight).
    bool timing() const { return disconnect_every_s > 0; }
};

/// Where a case's goldens are (absolute, resolved against the suite); empty = not compared.
struct Goldens {
    std::filesystem::path markers;  ///< stabilised markers (head space), C3D
    std::filesystem::path mesh;     ///< deformed face (mesh space), PC2
    std::filesystem::path stats;    ///< run statistics, JSON
};

/// What may differ from the goldens; each unset one does not apply.
struct Tolerances {
    std::optional<double> marker_rms_mm;   ///< per marker, RMS distance over the frames both have
    std::optional<double> marker_max_mm;   ///< per marker, largest distance
    std::optional<double> mesh_rms_mm;     ///< over every vertex of every frame both have
    std::optional<double> mesh_max_mm;     ///< largest vertex distance
    std::optional<std::int64_t> dropped;   ///< |dropped frames − golden's|
    std::optional<std::int64_t> predicted; ///< |predicted samples − golden's|
    std::optional<std::int64_t> rejected;  ///< |rejected samples − golden's|
    std::optional<std::int64_t> frames;    ///< |frames processed − golden's|
    std::optional<double> latency_p99_ms;  ///< budget on the p99 processing time (chain + face), ms
};

/// One case of a suite.
struct Case {
    std::string name;
    std::filesystem::path source;            ///< .mfl session log, or a .c3d / .trc take (absolute)
    replay::FrameRange frames;               ///< "frames": "A:B": the take's frames served (frame numbers)
    live::EngineOptions engine;              ///< pipeline and deformer settings
    std::vector<std::string> jig, stable;    ///< marker names (resolved against the source's layout)
    std::optional<std::filesystem::path> groups;  ///< layout JSON with the marker groups
    FaceSpec face;
    Faults faults;
    Goldens goldens;
    Tolerances tolerances;
    nlohmann::json json;                     ///< the case as written (merged with the defaults)
};

/// A whole suite.
struct Suite {
    std::filesystem::path path;  ///< the suite file
    std::vector<Case> cases;
};

/// Reads a suite. Throws IoError, FormatError (the file, the case and the key at fault).
Suite read_suite(const std::filesystem::path& path);

/// One case from its JSON (keys as in the README); paths resolve against `base`. Throws
/// FormatError naming `suite_file` (default: `base`) and `where`.
Case parse_case(const nlohmann::json& j, const std::filesystem::path& base, const std::string& where,
                const std::filesystem::path& suite_file = {});

/// The tolerances `check init` writes: tight on the markers and the mesh (a replay of the same
/// session is bit-identical), the counts exact, no latency budget.
nlohmann::json default_tolerances();

}  // namespace mofrag::check
