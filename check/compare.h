#pragma once
// Comparison of a case's outputs with its goldens, tolerance by tolerance.
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "check/run.h"
#include "check/suite.h"

namespace mofrag::check {

/// The outcome of one case.
struct CaseResult {
    std::string name;
    std::string verdict = "pass";       ///< pass | fail | error | updated
    /// One line per tolerance exceeded (and per golden missing), e.g.
    /// "marker LipUpper: RMS 0.42 mm > 0.10 mm, worst frame 1713".
    std::vector<std::string> failures;
    std::string error;                  ///< why the case could not run (verdict error)
    double seconds = 0;                 ///< wall time of the run, s
    CaseOutputs outputs;                ///< what it wrote (kept for failing cases)
    nlohmann::json measured = nlohmann::json::object();  ///< the compared figures (worst marker, …)
    std::string video;                  ///< --render-failures: the video written, or why none
    bool failed() const { return verdict == "fail" || verdict == "error"; }
};

/// Compares `out` with the goldens of `c` under its tolerances. Goldens that are configured
/// but missing fail the case ("run mofrag check --update"); so do goldens that cannot be read
/// (one line naming the file; C3D goldens are read strictly) and a case with nothing to compare.
/// Throws IoError / FormatError for unreadable outputs.
CaseResult compare_case(const Case& c, const CaseOutputs& out);

}  // namespace mofrag::check
