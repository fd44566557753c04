#include "synth/corpus_build.h"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <csignal>
#include <cstdlib>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <cstdio>
#include <ctime>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "clean/clean.h"
#include "core/error.h"
#include "replay/json_file.h"
#include "replay/c3d.h"
#include "replay/layout_json.h"
#include "replay/take_io.h"
#include "replay/textgrid.h"
#include "synth/corpus_io.h"
#include "synth/phones.h"
#include "synth/prompt_suggest.h"

namespace mofrag::synth {

namespace fs = std::filesystem;

std::string resolve_source(const std::string& source, bool all_truth) {
    if (source != "auto" && source != "truth" && source != "clean" && source != "raw")
        throw UsageError("--source must be auto, truth, clean or raw, got '" + source + "'");
    return source == "auto" ? (all_truth ? "truth" : "clean") : source;
}

CorpusTake indexed_take(const fs::path& take_path, const Take& raw, const std::optional<Take>& truth,
                        const std::optional<MarkerLayout>& folder_layout, const MarkerLayout& layout,
                        const std::string& source, std::map<std::string, Eigen::Vector3d>& head_frame,
                        std::vector<std::string>* warnings) {
    const std::string name = take_path.stem().string();
    const fs::path dir = take_path.parent_path();
    if (raw.phones.empty())
        throw Error((dir / (name + ".TextGrid")).string() + ": missing, or has no \"phones\" tier");
    Take motion;
    if (source == "truth") {
        if (!truth) throw UsageError("--source truth: " + (dir / "truth" / (name + ".c3d")).string() + " is missing");
        motion = *truth;
    } else if (source == "clean") {
        clean::CleanOptions co;
        co.stabilize = true;
        Take in = raw;
        if (folder_layout) clean::apply_layout(in, *folder_layout);
        auto cleaned = clean::clean(in, co);
        motion = std::move(cleaned.take);
        if (head_frame.empty()) head_frame = mean_positions(motion, cleaned.report.jig);
        if (!align_to_reference(motion, head_frame) && warnings)
            warnings->push_back(name + ": fewer than 3 jig markers in common with the corpus's head frame; left in its own");
    } else {
        motion = raw;
    }
    if (std::abs(motion.rate_hz - raw.rate_hz) > 1e-6) throw Error(name + ": truth and capture frame rates differ");
    return corpus_take(name, motion, raw.phones, raw.words, layout);
}

UnitDatabase database_from_folder(const fs::path& dir, const std::string& source, std::vector<Eigen::MatrixXd>* truth_out,
                                  Progress* progress, std::vector<std::string>* warnings) {
    resolve_source(source, false);  // a bad name fails before any file is read
    const auto folder = read_corpus_folder(dir);
    bool all_truth = true;
    for (const auto& t : folder.truth) all_truth &= t.has_value();
    BuildInfo info;
    info.source = resolve_source(source, all_truth);
    const MarkerLayout layout = folder.layout ? *folder.layout : folder.takes.front().layout;
    // Cleaned takes are stabilised each in the head frame of its own reference pose; they are
    // moved into one head frame: the one the folder declares (the built-in corpus: that of
    // truth/), else that of the first take.
    if (info.source == "clean") info.head_frame = declared_jig_positions(dir);
    std::vector<CorpusTake> takes;
    std::vector<Eigen::MatrixXd> truth;
    for (size_t k = 0; k < folder.takes.size(); ++k) {
        const Take& raw = folder.takes[k];
        const fs::path path = dir / (folder.names[k] + ".c3d");
        takes.push_back(indexed_take(path, raw, folder.truth[k], folder.layout, layout, info.source, info.head_frame,
                                     warnings));
        if (truth_out) {
            if (folder.truth[k]) {
                Take t = *folder.truth[k];
                reorder_markers(t, layout);
                truth.push_back(take_matrix(t));
            } else {
                truth.push_back(takes.back().X);
            }
        }
        if (progress) progress->update(static_cast<std::int64_t>(k + 1));
    }
    auto db = UnitDatabase::build(layout, folder.takes.front().rate_hz, std::move(takes));
    db.set_build_info(std::move(info));
    if (truth_out) {
        // The database may trim a frame-or-so of label overhang; keep truth the same length.
        for (int k = 0; k < db.take_count(); ++k)
            if (truth[static_cast<size_t>(k)].rows() != db.takes()[static_cast<size_t>(k)].X.rows())
                truth[static_cast<size_t>(k)].conservativeResize(db.takes()[static_cast<size_t>(k)].X.rows(), Eigen::NoChange);
        *truth_out = std::move(truth);
    }
    return db;
}

// ---------------------------------------------------------------------------------------
// corpus add

namespace {

std::string utc_now() {
    const std::time_t t = std::chrono::system_clock::to_time_t(std::chrono::system_clock::now());
    std::tm tm{};
    gmtime_r(&t, &tm);
    char buf[32];
    std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
    return buf;
}

// A take argument: NAME.c3d, or its stem.
fs::path take_c3d(const fs::path& arg) {
    fs::path p = arg;
    if (p.extension() != ".c3d") p += ".c3d";
    if (!fs::is_regular_file(p)) throw IoError(p, "no such take (give NAME.c3d or its stem NAME)");
    return p;
}

struct LabelVerdict {
    bool flagged = false;
    std::string reason;
    std::optional<double> score;
};

LabelVerdict read_label_json(const fs::path& path) {
    const nlohmann::json j = replay::read_json_file(path);
    if (!j.is_object() || !j.contains("flagged") || !j["flagged"].is_boolean())
        throw FormatError(path, "expected an object with a boolean \"flagged\"");
    LabelVerdict v;
    v.flagged = j["flagged"].get<bool>();
    if (j.contains("reason") && j["reason"].is_string()) v.reason = j["reason"].get<std::string>();
    if (j.contains("score") && j["score"].is_number()) v.score = j["score"].get<double>();
    return v;
}

bool name_taken(const fs::path& dir, const UnitDatabase& db, const std::set<std::string>& batch, const std::string& n) {
    return batch.count(n) || db.take_index(n) >= 0 || fs::exists(dir / (n + ".c3d")) || fs::exists(dir / (n + ".trc")) ||
           fs::exists(dir / (n + ".wav")) || fs::exists(dir / (n + ".TextGrid")) || fs::exists(dir / "truth" / (n + ".c3d"));
}

int distinct_words(const UnitDatabase& db) { return static_cast<int>(corpus_units(db).words.size()); }

std::string seconds(double t) {
    std::ostringstream o;
    o << t;
    return o.str();
}

std::string interval_name(size_t k, const Segment& s) {
    return "interval " + std::to_string(k + 1) + " [" + seconds(s.start_s) + " s, " + seconds(s.end_s) + " s]";
}

// The labels a take brings into the corpus, checked before anything is copied: a TextGrid is
// written by hand or by other tools, and an interval that starts before the take, overlaps
// its neighbour or names a phone the voice lacks would be indexed as it is and spoil every
// unit cut from it. Intervals are numbered as Praat numbers them (from 1, empty ones too).
void check_labels(const fs::path& path, const std::vector<std::string>& phone_set) {
    const replay::TextGrid grid = replay::read_textgrid(path);
    const std::set<std::string> known(phone_set.begin(), phone_set.end());
    auto check_tier = [&](const replay::TextGridTier& tier, bool phones) {
        size_t latest = 0;  // the interval that ends last so far
        for (size_t k = 0; k < tier.intervals.size(); ++k) {
            const Segment& s = tier.intervals[k];
            const std::string where = "tier \"" + tier.name + "\" " + interval_name(k, s);
            if (s.start_s < 0) throw FormatError(path, where + ": starts before 0 s");
            if (k > 0 && s.start_s < tier.intervals[latest].end_s - 1e-9)
                throw FormatError(path, where + " overlaps " + interval_name(latest, tier.intervals[latest]));
            if (k == 0 || s.end_s > tier.intervals[latest].end_s) latest = k;
            if (!phones) continue;
            const std::string p = normalise_phone(s.label);
            const bool ok = known.empty() ? viseme_class(p) >= 0 : known.count(p) > 0;
            if (!ok) throw FormatError(path, where + ": \"" + s.label + "\" is not a phone of the voice's phone set");
        }
    };
    for (const char* name : {"phones", "phone", "phonemes"})
        if (const auto* t = grid.tier(name)) {
            check_tier(*t, true);
            break;
        }
    for (const char* name : {"words", "word"})
        if (const auto* t = grid.tier(name)) {
            check_tier(*t, false);
            break;
        }
}

// Test hook: MOFRAG_TEST_CRASH_AT=STAGE makes the add kill its own process (SIGKILL, as a
// crash or `kill -9` would) when it reaches STAGE ("copied": the first take file is in the
// staging folder; "staged": the staging folder is complete; "committed": the new database is
// in place; "moved": the first take file is in place). Tests use it to check that a later
// writer completes or rolls back the add; nothing else sets it.
void crash_point(const char* stage) {
    const char* at = std::getenv("MOFRAG_TEST_CRASH_AT");
    if (at && std::strcmp(at, stage) == 0) ::kill(::getpid(), SIGKILL);
}

// An add is staged in DIR/.adding.partial/ (take files laid out as in the corpus, and the new
// units.mfdb), renamed to DIR/.adding/ once every file is written. Renaming .adding/units.mfdb
// over DIR/units.mfdb is the commit point; then the take files are moved into place and
// .adding/ removed. So after a crash at any point the folder says which side it is on:
// .adding.partial/, or .adding/ still holding units.mfdb, is an add not made (removed);
// .adding/ without units.mfdb is a made add whose files are still to be moved.
const char* const kPartial = ".adding.partial";
const char* const kStaged = ".adding";

// Moves every file below `from` to the same relative path below `to` (creating folders),
// then removes `from`. Repeatable: a file already moved is no longer below `from`.
void move_staged_files(const fs::path& from, const fs::path& to) {
    std::vector<fs::path> files;
    for (const auto& e : fs::recursive_directory_iterator(from))
        if (!e.is_directory()) files.push_back(e.path());
    std::sort(files.begin(), files.end());
    bool first = true;
    for (const auto& f : files) {
        const fs::path dst = to / f.lexically_relative(from);
        std::error_code ec;
        fs::create_directories(dst.parent_path(), ec);
        fs::rename(f, dst, ec);
        if (ec)
            throw IoError(dst, "cannot move into place: " + ec.message() + " (the add is recorded in units.mfdb; the "
                               "next corpus add or build moves its files from " + from.string() + ")");
        if (first) crash_point("moved");
        first = false;
    }
    std::error_code ec;
    fs::remove_all(from, ec);
}

// The take names of a staged add (the stems of its NAME.c3d files).
std::vector<std::string> staged_takes(const fs::path& staged) {
    std::vector<std::string> out;
    std::error_code ec;
    for (const auto& e : fs::directory_iterator(staged, ec))
        if (e.path().extension() == ".c3d") out.push_back(e.path().stem().string());
    std::sort(out.begin(), out.end());
    return out;
}

std::string joined_names(const std::vector<std::string>& names) {
    std::string out;
    for (const auto& n : names) out += (out.empty() ? "" : " ") + n;
    return out;
}

// The files of one add, staged in DIR/.adding.partial/ and committed together; anything
// staged is removed if the add does not reach its commit point.
class Staging {
public:
    explicit Staging(const fs::path& dir) : dir_(dir), partial_(dir / kPartial), staged_(dir / kStaged) {
        std::error_code ec;
        fs::create_directory(partial_, ec);
        if (ec) throw IoError(partial_, "cannot create the staging folder: " + ec.message());
    }
    ~Staging() {
        if (committed_) return;
        std::error_code ec;
        fs::remove_all(partial_, ec);
        fs::remove_all(staged_, ec);
    }
    Staging(const Staging&) = delete;
    Staging& operator=(const Staging&) = delete;

    /// Where the staged copy of `dst` (a path below the corpus folder) is written.
    fs::path stage(const fs::path& dst) {
        const fs::path tmp = partial_ / dst.lexically_relative(dir_);
        std::error_code ec;
        fs::create_directories(tmp.parent_path(), ec);
        if (ec) throw IoError(tmp.parent_path(), "cannot create: " + ec.message());
        destinations_.push_back(dst);
        return tmp;
    }
    void copy(const fs::path& from, const fs::path& dst) {
        copy_bytes(from, stage(dst));
        if (destinations_.size() == 1) crash_point("copied");
    }
    // A plain read / write copy, so that a failing write says why (a full disk, a size limit).
    static void copy_bytes(const fs::path& from, const fs::path& to) {
        const int in = ::open(from.c_str(), O_RDONLY | O_CLOEXEC);
        if (in < 0) throw IoError(from, std::string("cannot open: ") + std::strerror(errno));
        const int out = ::open(to.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
        if (out < 0) {
            const int e = errno;
            ::close(in);
            throw IoError(to, std::string("cannot create: ") + std::strerror(e));
        }
        std::vector<char> buf(1 << 16);
        int error = 0;
        for (;;) {
            const ssize_t n = ::read(in, buf.data(), buf.size());
            if (n < 0 && errno == EINTR) continue;
            if (n < 0) {
                error = errno;
                break;
            }
            if (n == 0) break;
            for (ssize_t done = 0; done < n && error == 0;) {
                const ssize_t w = ::write(out, buf.data() + done, static_cast<size_t>(n - done));
                if (w < 0 && errno == EINTR) continue;
                if (w <= 0) error = w < 0 ? errno : ENOSPC;
                else done += w;
            }
            if (error) break;
        }
        ::close(in);
        // On disk before the commit point names it.
        if (error == 0 && ::fsync(out) != 0) error = errno;
        if (::close(out) != 0 && error == 0) error = errno;
        if (error) throw IoError(to, "cannot copy " + from.string() + ": " + std::strerror(error));
    }
    /// Commits: the staging folder is complete (renamed to .adding/), the new database
    /// (`db_file`, a file staged with stage()) replaces DIR/units.mfdb, and the staged take
    /// files are moved into place.
    void commit(const fs::path& db_file) {
        for (const auto& dst : destinations_)
            if (dst != db_file && fs::exists(dst)) throw IoError(dst, "appeared while adding; nothing added");
        std::error_code ec;
        fs::rename(partial_, staged_, ec);
        if (ec) throw IoError(staged_, "cannot complete the staging folder: " + ec.message());
        crash_point("staged");
        fs::rename(staged_ / db_file.lexically_relative(dir_), db_file, ec);
        if (ec) throw IoError(db_file, "cannot move into place: " + ec.message());
        committed_ = true;
        crash_point("committed");
        move_staged_files(staged_, dir_);
    }

private:
    fs::path dir_, partial_, staged_;
    std::vector<fs::path> destinations_;
    bool committed_ = false;
};

bool same_bytes(const fs::path& a, const fs::path& b) {
    std::error_code ec;
    if (!fs::is_regular_file(a, ec) || !fs::is_regular_file(b, ec) || fs::file_size(a, ec) != fs::file_size(b, ec))
        return false;
    std::ifstream x(a, std::ios::binary), y(b, std::ios::binary);
    std::vector<char> p(1 << 16), q(1 << 16);
    while (x && y) {
        x.read(p.data(), static_cast<std::streamsize>(p.size()));
        y.read(q.data(), static_cast<std::streamsize>(q.size()));
        if (x.gcount() != y.gcount() || !std::equal(p.begin(), p.begin() + x.gcount(), q.begin())) return false;
    }
    return !x.bad() && !y.bad();
}

// The name under which the corpus already holds this very take, if it does: the database has
// the take (under its own name, or NAME_2, NAME_3, … as --rename gives it) and its files in the
// corpus are byte for byte the ones given. What a repeated add finds, e.g. after a crash that
// the add survived.
std::optional<std::string> added_as(const fs::path& dir, const UnitDatabase& db, const fs::path& c3d) {
    const std::string stem = c3d.stem().string();
    const fs::path src = c3d.parent_path();
    const fs::path truth = src / "truth" / (stem + ".c3d");
    for (int k = 1;; ++k) {
        const std::string name = k == 1 ? stem : stem + "_" + std::to_string(k);
        const bool held = db.take_index(name) >= 0;
        if (!held && !fs::exists(dir / (name + ".c3d"))) {
            if (k == 1) continue;
            return std::nullopt;
        }
        bool same = held;
        for (const char* ext : {".c3d", ".wav", ".TextGrid"})
            same = same && same_bytes(src / (stem + ext), dir / (name + ext));
        same = same && (!fs::exists(truth) || same_bytes(truth, dir / "truth" / (name + ".c3d")));
        if (same) return name;
    }
}

}  // namespace

std::string recover_interrupted_add(const fs::path& dir) {
    std::error_code ec;
    const fs::path partial = dir / kPartial, staged = dir / kStaged;
    std::string said;
    if (fs::exists(partial, ec)) {
        const auto names = staged_takes(partial);
        fs::remove_all(partial, ec);
        if (ec) throw IoError(partial, "cannot remove an interrupted add: " + ec.message());
        said = "an add interrupted before it was recorded (" + joined_names(names) + ") was rolled back";
    }
    if (fs::exists(staged, ec)) {
        const auto names = staged_takes(staged);
        if (fs::exists(database_path(staged), ec)) {
            fs::remove_all(staged, ec);
            if (ec) throw IoError(staged, "cannot remove an interrupted add: " + ec.message());
            said = "an add interrupted before it was recorded (" + joined_names(names) + ") was rolled back";
        } else {
            move_staged_files(staged, dir);
            said = "an add interrupted after it was recorded (" + joined_names(names) + ") was completed";
        }
    }
    return said.empty() ? said : dir.string() + ": " + said;
}

replay::OutputLock corpus_write_lock(const fs::path& dir, std::vector<std::string>* warnings) {
    if (!fs::is_directory(dir)) throw IoError(dir, "not a corpus folder");
    replay::OutputLock lock = replay::OutputLock::acquire(dir, "the corpus", true);
    const std::string said = recover_interrupted_add(dir);
    if (!said.empty() && warnings) warnings->push_back(said);
    return lock;
}

AddReport add_to_corpus(const fs::path& dir, const std::vector<fs::path>& take_args, const AddOptions& options,
                        std::vector<std::string>* warnings) {
    if (!fs::is_directory(dir)) throw IoError(dir, "not a corpus folder");
    if (take_args.empty()) throw UsageError("corpus add: give at least one TAKE");
    const replay::OutputLock lock = corpus_write_lock(dir, warnings);
    const fs::path db_path = database_path(dir);
    if (!fs::exists(db_path)) throw IoError(db_path, "missing: build the corpus first with `mofrag corpus build`");
    const UnitDatabase db = UnitDatabase::load(db_path);
    const BuildInfo info = db.build_info();
    if (info.source.empty())
        throw Error(db_path.string() + ": does not record how its motion was made (an older database): rebuild it with "
                    "`mofrag corpus build " + dir.string() + "` before adding takes");
    std::optional<MarkerLayout> folder_layout;
    if (fs::exists(dir / "layout.json")) folder_layout = replay::read_layout_json(dir / "layout.json");
    auto head_frame = info.head_frame;

    AddReport report;
    std::vector<CorpusTake> takes;
    std::set<std::string> batch;
    struct Copy {
        fs::path from, to;
    };
    std::vector<Copy> copies;
    for (const auto& arg : take_args) {
        const fs::path c3d = take_c3d(arg);
        const std::string stem = c3d.stem().string();
        if (const auto as = added_as(dir, db, c3d)) {
            if (warnings)
                warnings->push_back(c3d.string() + ": the corpus already has this take as " + *as +
                                    " (the same files); not added again");
            report.skipped.push_back(*as);
            continue;
        }
        const fs::path src = c3d.parent_path();
        for (const char* ext : {".wav", ".TextGrid"})
            if (!fs::is_regular_file(src / (stem + ext)))
                throw IoError(src / (stem + ext), std::string("missing: a take needs NAME.c3d, NAME.wav and NAME.TextGrid"));
        AddedTake added;
        added.from = c3d;
        const fs::path label = src / (stem + ".label.json");
        if (fs::exists(label)) {
            const auto v = read_label_json(label);
            if (v.flagged && !options.accept) {
                std::string why = label.string() + ": the labelling flagged this take";
                if (!v.reason.empty()) why += " (" + v.reason + ")";
                throw Error(why + "; listen to it, then give --accept to add it anyway");
            }
            added.flagged = v.flagged;
        }
        std::string name = stem;
        if (name_taken(dir, db, batch, name)) {
            if (!options.rename)
                throw Error(c3d.string() + ": the corpus already has a take named " + name +
                            " (give --rename to add it as " + name + "_2)");
            for (int k = 2;; ++k)
                if (!name_taken(dir, db, batch, name = stem + "_" + std::to_string(k))) break;
        }
        batch.insert(name);
        added.name = name;

        // Strict: a WAV or TextGrid beside the take that cannot be read fails the add.
        replay::C3dReadOptions strict;
        strict.strict = true;
        Take raw = replay::read_take(c3d, strict);
        check_labels(src / (stem + ".TextGrid"), options.phone_set);
        if (raw.phones.empty())
            throw Error((src / (stem + ".TextGrid")).string() + ": has no \"phones\" tier, or it is empty");
        if (std::abs(raw.rate_hz - db.rate_hz()) > 1e-6)
            throw Error(c3d.string() + ": " + std::to_string(raw.rate_hz) + " Hz, the corpus is " +
                        std::to_string(db.rate_hz()) + " Hz");
        const fs::path truth_path = src / "truth" / (stem + ".c3d");
        std::optional<Take> truth;
        if (fs::exists(truth_path)) truth = replay::read_take(truth_path);
        if (info.source == "truth" && !truth)
            throw Error(c3d.string() + ": the corpus indexes truth motion (truth/NAME.c3d) and this take has none at " +
                        truth_path.string() + "; rebuild the corpus with `mofrag corpus build --source clean` to add captured takes");
        // The take is made under its corpus name, as a later full build would read it.
        CorpusTake t = indexed_take(dir / (name + ".c3d"), raw, truth, folder_layout, db.layout(), info.source,
                                    head_frame, warnings);
        added.phones = static_cast<int>(t.phones.size());
        added.duration_s = t.duration_s(db.rate_hz());
        takes.push_back(std::move(t));
        copies.push_back({c3d, dir / (name + ".c3d")});
        copies.push_back({src / (stem + ".wav"), dir / (name + ".wav")});
        copies.push_back({src / (stem + ".TextGrid"), dir / (name + ".TextGrid")});
        if (fs::exists(label)) copies.push_back({label, dir / (name + ".label.json")});
        if (truth) copies.push_back({truth_path, dir / "truth" / (name + ".c3d")});
        report.takes.push_back(std::move(added));
    }

    if (report.takes.empty()) {  // every take is in the corpus already: nothing to write
        report.before = report.after = db.coverage(options.phone_set);
        return report;
    }
    UnitDatabase grown = db;
    grown.append(std::move(takes));
    report.before = db.coverage(options.phone_set);
    report.after = grown.coverage(options.phone_set);
    CorpusAddition& a = report.addition;
    a.time_utc = utc_now();
    for (const auto& t : report.takes) a.takes.push_back(t.name);
    a.diphones_before = report.before.distinct_diphones;
    a.diphones_after = report.after.distinct_diphones;
    a.words_before = distinct_words(db);
    a.words_after = distinct_words(grown);
    const std::set<std::pair<std::string, std::string>> had(report.before.present.begin(), report.before.present.end());
    for (const auto& d : report.after.present)
        if (!had.count(d)) a.new_diphones.push_back(d.first + "-" + d.second);
    grown.add_addition(a);

    Staging staging(dir);
    for (const auto& c : copies) staging.copy(c.from, c.to);
    grown.save(staging.stage(db_path));
    staging.commit(db_path);
    return report;
}

}  // namespace mofrag::synth
