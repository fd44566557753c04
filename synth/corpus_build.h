#pragma once
#include <Eigen/Core>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "core/progress.h"
#include "core/take.h"
#include "replay/output_lock.h"
#include "synth/unit_database.h"

namespace mofrag::synth {

/// Motion a database indexes for `--source` auto|truth|clean|raw: "truth" (truth/NAME.c3d),
/// "clean" (the capture cleaned and stabilised), "raw" (as read); auto is "truth" when
/// `all_truth` (every take has truth/NAME.c3d), else "clean". Throws UsageError for another name.
std::string resolve_source(const std::string& source, bool all_truth);

/// One take as a corpus database indexes it (what `corpus build` and `corpus add` both do):
/// `source` "truth" takes `truth` (required), "clean" cleans and stabilises `raw` (in the
/// marker groups of `folder_layout` when given) and moves it rigidly into `head_frame` (jig
/// marker positions, mm, head space; when empty it is set from this take's jig markers),
/// "raw" takes `raw` as it is. `take_path` (NAME.c3d) names the take in errors. Throws Error
/// for a take without phone labels, a missing truth, or truth and capture at different rates.
/// A take left in its own head frame (fewer than 3 jig markers shared) adds a line to `warnings`.
CorpusTake indexed_take(const std::filesystem::path& take_path, const Take& raw, const std::optional<Take>& truth,
                        const std::optional<MarkerLayout>& folder_layout, const MarkerLayout& layout,
                        const std::string& source, std::map<std::string, Eigen::Vector3d>& head_frame,
                        std::vector<std::string>* warnings);

/// Unit database of a corpus folder built from all its takes (`corpus build`), with its
/// BuildInfo (resolved source, head frame) set. `truth_out` (optional) receives per take the
/// motion to evaluate against: truth/ when present, else the database motion.
UnitDatabase database_from_folder(const std::filesystem::path& dir, const std::string& source,
                                  std::vector<Eigen::MatrixXd>* truth_out, Progress* progress = nullptr,
                                  std::vector<std::string>* warnings = nullptr);

/// Options of add_to_corpus().
struct AddOptions {
    bool rename = false;  ///< a name the corpus has becomes NAME_2, NAME_3, … (else an error)
    bool accept = false;  ///< add takes that NAME.label.json flags
    std::vector<std::string> phone_set;  ///< coverage measured against it (empty: the corpus's phones)
};

/// One take that add_to_corpus() brought in.
struct AddedTake {
    std::filesystem::path from;  ///< the NAME.c3d given
    std::string name;            ///< its name in the corpus
    bool flagged = false;        ///< its label.json flagged it (added because of --accept)
    int phones = 0;
    double duration_s = 0;
};

/// What add_to_corpus() did.
struct AddReport {
    std::vector<AddedTake> takes;
    std::vector<std::string> skipped;  ///< takes given that the corpus already holds (same name, same files)
    CorpusAddition addition;  ///< also recorded in the database
    Coverage before, after;
};

/// Adds takes to the corpus folder `dir` whose DIR/units.mfdb exists. Each entry of `takes`
/// is NAME.c3d or its stem, with NAME.wav and NAME.TextGrid ("phones" and "words" tiers)
/// beside it, optional truth/NAME.c3d below it and optional NAME.label.json (from labelling:
/// "text", "score", "flagged", "reason"). Each take is made as its database was built
/// (BuildInfo) and appended (UnitDatabase::append; the database's takes are not read again);
/// its files are copied into `dir` under its corpus name, never over an existing file. All
/// or nothing: on any error `dir` and units.mfdb are left as they were, and a crash (even
/// SIGKILL) at any point leaves the corpus before or after the add: the files are staged in
/// DIR/.adding.partial/, the rename of the new units.mfdb over the old one commits, and the
/// next writer (corpus_write_lock()) finishes or undoes what a crash left. The corpus is
/// locked for the add (corpus_write_lock()). A take the corpus already holds (same name,
/// byte-identical files) is skipped with a warning, so a repeated add succeeds. Throws Error naming
/// the take (clash without `rename`, flagged without `accept`, missing WAV or TextGrid),
/// FormatError for an unreadable file, IoError for a failed write.
AddReport add_to_corpus(const std::filesystem::path& dir, const std::vector<std::filesystem::path>& takes,
                        const AddOptions& options, std::vector<std::string>* warnings = nullptr);

/// Completes or rolls back an add_to_corpus() in the corpus folder `dir` that a crash
/// interrupted: staged files of an add not yet recorded in units.mfdb are removed, those of
/// one recorded are moved into place. Call it holding the corpus's lock. Returns one line
/// saying what it did ("DIR: an add interrupted after it was recorded (take_031) was
/// completed"), empty when there was nothing to do. Throws IoError if a file cannot be moved.
std::string recover_interrupted_add(const std::filesystem::path& dir);

/// Opens the corpus folder `dir` for writing (`corpus add`, `corpus build`): takes its lock
/// (replay::OutputLock on DIR/.mofrag.lock, held until the returned lock is destroyed; the
/// kernel drops it if the process dies), then runs recover_interrupted_add(), whose line (if
/// any) goes to `warnings`. Throws IoError for a missing folder or when another mofrag process
/// is writing the corpus ("the corpus is being written by another mofrag process (pid N)").
replay::OutputLock corpus_write_lock(const std::filesystem::path& dir, std::vector<std::string>* warnings = nullptr);

}  // namespace mofrag::synth
