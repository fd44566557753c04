#pragma once
// Binding a studio's markers to a face mesh: the mesh's units and up axis, the take's neutral
// frame and rigid head (jig) markers, a similarity fit of the neutral face markers to the
// mesh surface (automatic initial guess + point-to-surface ICP with scale), one mesh vertex
// per marker and the marker's group from its place on the face.
#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "bind/binding_file.h"
#include "core/mesh.h"
#include "core/take.h"

namespace mofrag::bind {

/// Settings of bind_take.
struct BindOptions {
    std::optional<std::int64_t> neutral_frame;  ///< take frame of the neutral face; none = chosen
    char up_axis = 0;                           ///< the mesh's up axis 'x', 'y', 'z'; 0 = auto
    double mesh_units_mm = 0;                   ///< mm per mesh unit (1, 10, 1000); 0 = auto
    std::map<std::string, int> landmarks;       ///< marker name → mesh vertex, for the initial guess
    double jig_tolerance_mm = 0.5;              ///< a jig pair's distance varies less than this
    /// The head band named by the user (take marker names; none = found from rigidity).
    std::optional<std::vector<std::string>> jig_names;
    /// A band is taken only when the next most rigid marker set (sharing at most one of its
    /// markers) varies this many times as much (strain, see head_band); else bind refuses.
    double band_margin = 1.5;
    double flag_mm = 3;                         ///< markers farther than this from the surface are flagged
    bool valid(std::string* why) const;
};

/// Face landmarks estimated on the mesh (mesh space, mm).
struct FaceLandmarks {
    Eigen::Vector3d nose_tip = Eigen::Vector3d::Zero();
    Eigen::Vector3d mouth = Eigen::Vector3d::Zero();   ///< centre of the mouth line
    Eigen::Vector3d eye_l = Eigen::Vector3d::Zero(), eye_r = Eigen::Vector3d::Zero();
    Eigen::Vector3d lateral = Eigen::Vector3d::UnitX();  ///< unit, towards +lateral side
    Eigen::Vector3d up = Eigen::Vector3d::UnitY();       ///< unit
    Eigen::Vector3d forward = Eigen::Vector3d::UnitZ();  ///< unit, out of the face
};

/// What bind_take found, with the binding to write.
struct BindResult {
    Binding binding;
    std::string units_note, up_note, neutral_note, jig_note, landmarks_note;  ///< how each was decided (one line each)
    FaceLandmarks landmarks;
    double median_mm = 0, rms_mm = 0, max_mm = 0;   ///< marker-to-surface distances after the fit
    std::vector<std::string> flagged;              ///< markers farther than flag_mm from the surface
    std::vector<std::string> left_out;             ///< markers seen in fewer than half of the frames
    int starts = 0;                                ///< initial guesses tried
    double best_score_mm = 0, second_score_mm = 0; ///< trimmed RMS of the best and next-best distinct fits
    /// How clearly the band stands out: the next most rigid marker set's strain over the
    /// band's (≥ 1; ≥ band_margin to be taken); 0 when the band was named or there is none.
    double band_confidence = 0;
};

/// The head band found from rigidity over a whole take.
struct HeadBand {
    std::vector<int> rows;       ///< band markers, take rows in row order; empty = none found
    std::vector<int> seed;       ///< the most rigid 3 or 4 of them, take rows
    double strain = INFINITY;    ///< the band's rigidity: largest pairwise strain, %
    double next_strain = INFINITY;  ///< the most rigid other set (≤ 1 marker shared with the band), %
    double confidence() const { return rows.empty() ? 0 : next_strain / std::max(strain, 1e-9); }
    std::string note;            ///< one line: the band, its strain and the next set's
};

/// The head band of `take`: of every 4 markers (3 when no 4 are rigid) among `rows` that are
/// not on one line, the set whose pairwise distances vary least relative to their length over
/// the take (strain: the 95th percentile of |d − median d| over median d, %; a band is rigid,
/// so only noise moves it, while skin stretches with the distance). A weak band (confidence
/// below `margin`) is grown by every marker as rigid with all of it (within 1.5 × the band's
/// own variation, mm), for the fit to sort the still face markers from the band.
/// `next_strain` is the most rigid set that shares at most one marker with it: the evidence
/// that the band is not face markers that held still. Four markers are preferred to three
/// when their confidence reaches `margin` or beats the three's.
HeadBand head_band(const Take& take, const std::vector<int>& rows, double margin = 1.5);

/// mm per unit of `mesh` judged from its size (a head is ~200–300 mm tall): 1, 10 or 1000.
double auto_mesh_units_mm(const Mesh& mesh, std::string* note = nullptr);

/// Markers of `take` whose pairwise distances stay within `tolerance_mm` over the take (the
/// largest such rigid cluster, ≥ 3 markers; 95th percentile of the deviation from each pair's
/// median distance), grown by the markers within `grow` × tolerance of every member, in take
/// row order; empty when there is none. `rows`: the markers to consider (null = all).
std::vector<int> rigid_cluster(const Take& take, double tolerance_mm, const std::vector<int>* rows = nullptr,
                               double grow = 1);

/// Binds `take`'s markers to `mesh` (as read from `mesh_path`, in its own units). Throws
/// UsageError (bad options, a neutral frame outside the take) and FormatError (a take with
/// fewer than 4 face markers at the neutral frame, landmarks naming unknown markers or
/// vertices). `progress` receives one line per long step.
BindResult bind_take(const Mesh& mesh, const std::filesystem::path& mesh_path, const Take& take,
                     const std::string& take_name, const BindOptions& options,
                     const std::function<void(const std::string&)>& progress = {});

/// Reads a landmarks JSON: {"MARKER": VERTEX, …}. Throws IoError / FormatError.
std::map<std::string, int> read_landmarks(const std::filesystem::path& path);

/// Writes a check image (PNG): the mesh as shaded points with the bound markers over it,
/// front and side views. Throws IoError.
void write_preview(const std::filesystem::path& png, const Mesh& mesh_mm, const BindResult& r);

}  // namespace mofrag::bind
