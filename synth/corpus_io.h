#pragma once
#include <Eigen/Core>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "core/take.h"
#include "synth/synthesize.h"
#include "synth/unit_database.h"

namespace mofrag::synth {

/// The takes of a corpus folder: DIR/NAME.c3d (or .trc) with NAME.wav and NAME.TextGrid
/// ("phones" and "words" tiers) beside each, optional DIR/layout.json (marker groups,
/// vertices) and optional DIR/truth/NAME.c3d (clean head-space motion of the same take).
struct CorpusFolder {
    std::filesystem::path dir;
    std::optional<MarkerLayout> layout;   ///< from layout.json when present
    std::vector<std::string> names;       ///< take names (file stems), sorted
    std::vector<Take> takes;              ///< as read (raw capture), phones/words attached
    std::vector<std::optional<Take>> truth;  ///< truth/NAME.c3d when present
};

/// Reads every take of `dir` (sorted by name). Throws IoError for a missing folder, Error
/// for a folder without takes, FormatError for an unreadable file.
CorpusFolder read_corpus_folder(const std::filesystem::path& dir);

/// A corpus take from marker data and labels: positions into an X matrix in the order of
/// `layout` (by name), samples without a position filled by linear interpolation in time
/// (held at the ends). Throws Error naming the take and marker if a marker never has a
/// position, or if the labels end more than a frame after the motion.
CorpusTake corpus_take(const std::string& name, const Take& motion, const std::vector<PhoneSegment>& phones,
                       const std::vector<WordSegment>& words, const MarkerLayout& layout);

/// Head-space positions of the jig markers that a corpus folder declares: the entries of
/// DIR/manifest.json "layout" → "markers" that carry "rest_mm" (what `mofrag simulate` writes:
/// the head frame of truth/NAME.c3d), by marker name, mm. Empty when DIR has no manifest or it
/// declares none. Throws FormatError for a manifest that is not JSON.
std::map<std::string, Eigen::Vector3d> declared_jig_positions(const std::filesystem::path& dir);

/// Mean position (mm, the take's frame) of each named marker over the frames where it has a
/// position; names the take lacks or never sees are left out.
std::map<std::string, Eigen::Vector3d> mean_positions(const Take& take, const std::vector<std::string>& names);

/// Moves a head-stabilised take rigidly (rotation and translation, no scale; every sample of
/// every frame) so that the mean positions of the markers named in `reference` land on it in
/// the least-squares sense. Stabilisation leaves each take in the head frame of its own
/// reference pose; this puts every take of a corpus in one head frame, so fragments of
/// different takes join without an offset. Returns the RMS distance (mm) of those markers'
/// means from `reference` after the move, or std::nullopt (take unchanged) when fewer than 3
/// non-collinear markers are shared.
std::optional<double> align_to_reference(Take& take, const std::map<std::string, Eigen::Vector3d>& reference);

/// DIR/units.mfdb: where `mofrag corpus build` stores the unit database.
std::filesystem::path database_path(const std::filesystem::path& corpus_dir);

/// Files of one synthesised utterance, all in OUT_DIR with one stem:
/// STEM.c3d (markers), STEM.wav (audio, when present), STEM.TextGrid (tiers "phones",
/// "words", "units"), STEM.units.json (which take and phones each unit came from).
struct SynthFiles {
    std::filesystem::path c3d, wav, textgrid, units_json;
};
/// Writes those files and returns their paths. Throws IoError.
SynthFiles write_synth_outputs(const std::filesystem::path& out_dir, const std::string& stem, const SynthResult& result);

/// The units of a result as JSON text: {"text", "duration_s", "rate_hz", "frames", "units": [{"take",
/// "kind", "phones", "source_first_phone", "target_first_phone", "source_start_s", "source_end_s",
/// "target_start_s", "target_end_s", "target_cost", "join_cost"}], "joins": [{"time_s", "width_s"}]}.
std::string units_json(const SynthResult& result, int indent = 2);

/// X matrix (#frames × 3·#markers, mm) of a take's positions in its own layout order.
Eigen::MatrixXd take_matrix(const Take& take);

}  // namespace mofrag::synth
