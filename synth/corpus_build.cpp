#include "synth/corpus_build.h"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <cstdio>
#include <ctime>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>

#include "clean/clean.h"
#include "core/error.h"
#include "replay/json_file.h"
#include "replay/c3d.h"
#include "replay/layout_json.h"
#include "replay/take_io.h"
#include "synth/corpus_io.h"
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

// Files staged beside their destinations and moved into place together; anything done is
// undone if the transaction does not commit.
class Staging {
public:
    explicit Staging(fs::path dir) : dir_(std::move(dir)) {}
    ~Staging() {
        if (committed_) return;
        std::error_code ec;
        for (const auto& s : staged_) fs::remove(s.tmp, ec);
        for (const auto& dst : placed_) fs::remove(dst, ec);
        for (const auto& d : made_dirs_) fs::remove(d, ec);  // only if still empty
    }
    Staging(const Staging&) = delete;
    Staging& operator=(const Staging&) = delete;

    /// A temporary path for `dst` (in its folder, so the final move is a rename).
    fs::path stage(const fs::path& dst, bool replace = false) {
        const fs::path parent = dst.parent_path();
        if (!fs::exists(parent)) {
            std::error_code ec;
            fs::create_directories(parent, ec);
            if (ec) throw IoError(parent, "cannot create: " + ec.message());
            made_dirs_.push_back(parent);
        }
        std::string name = ".";
        name += dst.filename().string();
        name += ".adding";
        const fs::path tmp = parent / name;
        staged_.push_back({tmp, dst, replace});
        return tmp;
    }
    void copy(const fs::path& from, const fs::path& dst) {
        const fs::path tmp = stage(dst);
        copy_bytes(from, tmp);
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
        if (::close(out) != 0 && error == 0) error = errno;
        if (error) throw IoError(to, "cannot copy " + from.string() + ": " + std::strerror(error));
    }
    /// Moves every staged file into place, the last one staged (the database) last.
    void commit() {
        for (const auto& s : staged_) {
            if (!s.replace && fs::exists(s.dst)) throw IoError(s.dst, "appeared while adding; nothing added");
            std::error_code ec;
            fs::rename(s.tmp, s.dst, ec);
            if (ec) throw IoError(s.dst, "cannot move into place: " + ec.message());
            if (!s.replace) placed_.push_back(s.dst);
        }
        committed_ = true;
    }

private:
    fs::path dir_;
    struct Staged {
        fs::path tmp, dst;
        bool replace;
    };
    std::vector<Staged> staged_;
    std::vector<fs::path> placed_, made_dirs_;
    bool committed_ = false;
};

}  // namespace

AddReport add_to_corpus(const fs::path& dir, const std::vector<fs::path>& take_args, const AddOptions& options,
                        std::vector<std::string>* warnings) {
    if (!fs::is_directory(dir)) throw IoError(dir, "not a corpus folder");
    if (take_args.empty()) throw UsageError("corpus add: give at least one TAKE");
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
    grown.save(staging.stage(db_path, true));  // the commit point: moved last
    staging.commit();
    return report;
}

}  // namespace mofrag::synth
