#pragma once
// The stages of bind_take, in the order it runs them: the mesh's units and symmetry axis,
// the markers and the head band, the neutral frame, the fit, the surface binding with its
// flags, and the face's axes, landmarks and marker groups. Internal to bind/.
#include <Eigen/Core>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "bind/bind.h"
#include "geometry/closest_point.h"

namespace mofrag::bind::detail {

using geometry::SurfaceIndex;

/// printf-style note with up to three numbers.
std::string fmt(const char* f, double a, double b = 0, double c = 0);
/// Median of v (the upper one of an even count); 0 when empty.
double median(std::vector<double> v);
/// Rows `rows` of frame f, in `rows` order: #rows × 3, take space, mm.
Positions rows_of(const MarkerFrame& f, const std::vector<int>& rows);
/// Every marker of `rows` seen, with a finite position, in f.
bool all_valid(const MarkerFrame& f, const std::vector<int>& rows);
/// Frame indices spread evenly over `count` frames, at most about `n`.
std::vector<size_t> sample_frames(size_t count, size_t n);
/// Mean distance (mm) from each mirrored point of P (#points × 3) to its nearest original
/// point: 0 for a cloud symmetric about the plane through c with unit normal n.
double mirror_score(const Positions& P, const Eigen::Vector3d& c, const Eigen::Vector3d& n);
/// Centre of the bounding box of V (#points × 3), same space and units.
Eigen::Vector3d box_centre(const Eigen::MatrixX3d& V);
/// 'x', 'y' or 'z' for axis 0, 1, 2.
char axis_name(int a);
/// The one-line refusal of a take without a clear head band. Throws FormatError.
[[noreturn]] void refuse_band(const std::string& take_name, const std::string& detail, double margin);

/// The spread of the distance between markers i and j over the frames `frames` of `take`:
/// the 95th percentile of |d − median d| (mm), over the frames where both are seen; false
/// when they are seen together in fewer than half of the frames (or fewer than 3).
/// `median_mm`: the median distance, mm.
bool pair_spread(const Take& take, const std::vector<size_t>& frames, int i, int j, double* spread_mm,
                 double* median_mm);

// --- units and axes (units.cpp)

/// The coordinate axis (0, 1, 2) whose mirror through the bounding box centre maps the mesh
/// V (#vertices × 3, mm) most nearly onto itself: its left-right axis.
int symmetry_axis(const Eigen::MatrixX3d& V);
/// The face's lateral, up and forward axes on the mesh (mesh_mm: mesh space, mm) from the
/// bound markers of r.binding, the mesh's left-right axis and T (take → mesh); sets
/// r.landmarks' axes, r.binding.up_axis and r.up_note. Throws UsageError when --up-axis is
/// the left-right axis.
void face_axes(const Mesh& mesh_mm, int lr_axis, const Similarity& T, const BindOptions& o, BindResult& r);

// --- markers and the head band (band.cpp)

/// The take's markers sorted for the fit.
struct MarkerSets {
    std::vector<char> used;       ///< per take row: seen in at least half of the frames
    std::vector<int> seen_rows;   ///< used rows, in row order
    std::vector<int> jig;         ///< head band (named or found), take rows
    std::vector<int> band_seed;   ///< the most rigid 3 or 4 of a clear band found; else empty
    std::vector<int> face_rows;   ///< used rows not in the jig
    bool named = false;           ///< the band was named with --jig
    bool weak_band = false;       ///< the band found is only as rigid as still face markers
    std::string band_detail;      ///< why the band is not clear, for the refusal
};
/// Markers left out (r.left_out), the head band named or found (r.jig_note,
/// r.band_confidence) and the face markers. Throws FormatError / UsageError.
MarkerSets marker_sets(const Take& take, const std::string& take_name, const BindOptions& o, BindResult& r,
                       const std::function<void(const std::string&)>& say);

// --- neutral frame (neutral.cpp)

/// The neutral face the fit binds.
struct NeutralFace {
    std::int64_t frame = 0;   ///< take frame
    MarkerFrame averaged;     ///< the frames nearest it posed onto it and averaged (take space, mm)
    int frames_averaged = 0;  ///< 0: use the frame itself
};
/// The neutral frame given by o.neutral_frame, or the frame nearest the median face, with
/// r.neutral_note. Throws UsageError / FormatError.
NeutralFace neutral_face(const Take& take, const std::string& take_name, const BindOptions& o, const MarkerSets& ms,
                         BindResult& r, const std::function<void(const std::string&)>& say);

// --- fit (fit.cpp)

/// A similarity fit and its score.
struct Fit {
    Similarity T;
    double score = INFINITY;  ///< trimmed RMS distance to the surface, mm
};
/// Weighted similarity (Umeyama) mapping `from` onto `to` (#points × 3, same rows), weights
/// ≥ 0 (one per row); no scale when `scale` is false. Identity when every weight is 0.
Similarity umeyama_fit(const Positions& from, const Positions& to, const std::vector<double>& w, bool scale);
/// Point-to-surface ICP of X (#points × 3, take space, mm) from T, scale within [lo, hi],
/// trimmed to the nearest keep_fraction of the points.
Fit icp(const Positions& X, const SurfaceIndex& surface, Similarity T, int iterations, double lo, double hi,
        double keep_fraction = 0.85);
/// What the fit found.
struct FitOutcome {
    Fit best;                                ///< take → mesh
    Eigen::Vector3d cx = Eigen::Vector3d::Zero();  ///< centroid of the face markers fitted, take space, mm
    std::unique_ptr<SurfaceIndex> surface;   ///< the mesh component the markers landed on
};
/// Fits the neutral face nf's markers to mesh_mm (mesh space, mm), sorting a found band's
/// markers on the skin into ms.face_rows and the rest into ms.jig; sets r.starts,
/// r.second_score_mm, r.jig_note. Throws FormatError (landmarks, a band that does not come
/// off the skin) and UsageError.
FitOutcome fit_to_mesh(const Mesh& mesh_mm, const std::filesystem::path& mesh_path, int lr_axis, const Take& take,
                       const std::string& take_name, const BindOptions& o, const MarkerFrame& nf, std::int64_t neutral,
                       MarkerSets& ms, BindResult& r, const std::function<void(const std::string&)>& say);

// --- surface binding and flags (surface_binding.cpp)

/// One bound marker per face row (head space and surface point, mesh space, mm) and the jig
/// markers at rest, from the neutral face nf and the fit.
void bind_to_surface(const Take& take, const MarkerFrame& nf, const MarkerSets& ms, const FitOutcome& fit,
                     Binding& b);
/// The markers' distances to the surface (r.median_mm, r.rms_mm, r.max_mm) and the markers
/// farther than flag_mm (r.flagged).
void flag_markers(double flag_mm, BindResult& r);

// --- landmarks and groups (landmarks.cpp)

/// Nose tip, mouth line and eyes on the surface's profile (mesh space, mm), from r.landmarks'
/// axes and the bound markers; `centre`: the mesh's bounding box centre. Sets
/// r.landmarks_note.
void face_landmarks(const Mesh& mesh_mm, const SurfaceIndex& surface, const Eigen::Vector3d& centre, BindResult& r);
/// Each bound marker's group from its place relative to the landmarks.
void marker_groups(const Eigen::Vector3d& centre, BindResult& r);

}  // namespace mofrag::bind::detail
