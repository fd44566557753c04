#pragma once
// `mofrag check`: every case of a suite through the live path (check/run.h), compared with its
// goldens (check/compare.h), cases side by side; verdicts as a table, JSON and JUnit XML.
#include <filesystem>
#include <functional>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "check/compare.h"
#include "check/run.h"
#include "check/suite.h"

namespace mofrag::check {

/// What to render for a failing case with a face: its point cache beside the golden's.
struct FailureVideo {
    std::string case_name;
    std::filesystem::path output_pc2, golden_pc2;  ///< the face, output and golden (mesh space)
    std::filesystem::path mesh_obj;                ///< the neutral mesh both deform
    double rate_hz = 60;                           ///< frames per second of the point caches
    std::filesystem::path video;                   ///< DIR/CASE.mp4
};
/// Renders a FailureVideo (the app's viewer does: the check module never draws); returns a
/// line for the report. May throw mofrag::Error.
using RenderFailure = std::function<std::string(const FailureVideo& job)>;

struct CheckOptions {
    Speed speed = Speed::Max;
    int jobs = 1;                                  ///< cases run at once
    bool update = false;                           ///< (re)write the goldens from this run
    /// Where outputs go (DIR/CASE/); default SUITE_DIR/SUITE_STEM.out. Without `keep`,
    /// outputs of passing cases are removed; failing cases keep theirs.
    std::optional<std::filesystem::path> keep;
    std::optional<std::filesystem::path> render_failures;  ///< DIR for failure videos
    RenderFailure render;                          ///< required with render_failures
    bool valid(std::string* why) const;
};

/// Everything a check run found.
struct SuiteReport {
    std::filesystem::path suite;
    std::vector<CaseResult> cases;  ///< in suite order
    double seconds = 0;
    std::string speed;
    int passed() const;
    int failed() const;              ///< fail + error
    bool ok() const { return failed() == 0; }
};

/// Where a suite's outputs go by default: SUITE_DIR/SUITE_STEM.out.
std::filesystem::path default_output_dir(const std::filesystem::path& suite);

/// Runs every case. `progress` (any thread, serialised) gets each case as it starts
/// (verdict "running") and as it ends. Throws UsageError for bad options only: a case that
/// cannot run is reported with verdict error.
SuiteReport run_suite(const Suite& suite, const CheckOptions& options,
                      const std::function<void(const CaseResult&, int done, int total)>& progress = {});

/// The terminal table: one row per case (verdict, time, frames, worst figures) and the
/// failure lines under each failing case.
std::string table(const SuiteReport& r);
/// The same verdicts as JSON.
nlohmann::json to_json(const SuiteReport& r);
/// JUnit XML: one <testsuite>, a <testcase classname name time> per case, a <failure
/// message=...> (or <error>) with its lines.
std::string junit_xml(const SuiteReport& r);

/// `check init`: a suite with one case per take (.c3d, .trc) and session log (.mfl) in `dir`,
/// named after the file's stem, default tolerances, goldens under SUITE_DIR/goldens/. `face`
/// is written into every case when given. Throws IoError, UsageError (no inputs).
nlohmann::json init_suite(const std::filesystem::path& dir, const std::filesystem::path& out,
                          const std::optional<nlohmann::json>& face = std::nullopt);

}  // namespace mofrag::check
