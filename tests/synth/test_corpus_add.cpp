// corpus suggest and corpus add on built-in corpora: growth of a corpus that misses diphones,
// the incremental database against a full build, and the errors of a bad take.
#include <gtest/gtest.h>

#include <unistd.h>

#include <fstream>
#include <functional>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "core/error.h"
#include "replay/output_lock.h"
#include "replay/textgrid.h"
#include "synth/corpus_io.h"
#include "synth/phones.h"
#include "synth/select.h"
#include "synth/unit_database.h"
#include "tests/support/test_support.h"
#include "tts/festival.h"

using namespace mofrag;
namespace fs = std::filesystem;

namespace {

std::string mofrag_cmd() { return test::mofrag_binary().string(); }

void write_lines(const fs::path& path, const std::vector<std::string>& lines) {
    std::ofstream out(path);
    for (const auto& l : lines) out << l << '\n';
}

// The grammar's "am" / "pm" as Festival is given them (what `mofrag simulate` speaks).
std::string spoken(std::string s) {
    for (const char* w : {"am", "pm"}) {
        const std::string tail = std::string(" ") + w;
        if (s.size() >= tail.size() && s.compare(s.size() - tail.size(), tail.size(), tail) == 0)
            s = s.substr(0, s.size() - tail.size()) + " " + w[0] + ".m.";
    }
    return s;
}

void simulate(const fs::path& out, const std::vector<std::string>& prompts, int seed) {
    const fs::path file = out.string() + ".prompts.txt";
    write_lines(file, prompts);
    const auto r = test::run_command(mofrag_cmd() + " simulate --out " + out.string() + " --text " + file.string() +
                                     " --seed " + std::to_string(seed));
    ASSERT_EQ(r.exit_code, 0) << r.err;
}

// Every file below `dir` with its bytes: what "the folder is unchanged" compares.
std::map<std::string, std::string> snapshot(const fs::path& dir) {
    std::map<std::string, std::string> out;
    for (const auto& e : fs::recursive_directory_iterator(dir))
        out[fs::relative(e.path(), dir).string()] = e.is_regular_file() ? test::read_file(e.path()) : "<dir>";
    return out;
}

fs::path copy_folder(const fs::path& from, const std::string& tag) {
    const auto to = test::temp_dir(tag) / "corpus";
    fs::copy(from, to, fs::copy_options::recursive);
    return to;
}

// Unit for unit: the same takes in the same order with the same motion (bit for bit) and
// labels, the same phone ids and the same suffix array.
void expect_same_units(const synth::UnitDatabase& a, const synth::UnitDatabase& b) {
    ASSERT_EQ(a.take_count(), b.take_count());
    for (int k = 0; k < a.take_count(); ++k) {
        const auto& x = a.takes()[static_cast<size_t>(k)];
        const auto& y = b.takes()[static_cast<size_t>(k)];
        EXPECT_EQ(x.name, y.name);
        EXPECT_EQ(x.text, y.text);
        ASSERT_EQ(x.X.rows(), y.X.rows()) << x.name;
        ASSERT_EQ(x.X.cols(), y.X.cols()) << x.name;
        EXPECT_TRUE(x.X == y.X) << x.name << ": max difference " << (x.X - y.X).cwiseAbs().maxCoeff() << " mm";
        ASSERT_EQ(x.phones.size(), y.phones.size()) << x.name;
        for (size_t j = 0; j < x.phones.size(); ++j) {
            EXPECT_EQ(x.phones[j].label, y.phones[j].label);
            EXPECT_EQ(x.phones[j].start_s, y.phones[j].start_s);
            EXPECT_EQ(x.phones[j].end_s, y.phones[j].end_s);
        }
        EXPECT_EQ(x.words.size(), y.words.size()) << x.name;
    }
    ASSERT_EQ(a.phone_count(), b.phone_count());
    for (int i = 0; i < a.phone_count(); ++i) EXPECT_EQ(a.phone_name(i), b.phone_name(i));
    EXPECT_EQ(a.index().text(), b.index().text());
    EXPECT_EQ(a.index().sa(), b.index().sa());
    EXPECT_EQ(a.index().lcp(), b.index().lcp());
    EXPECT_EQ(a.position_scale(), b.position_scale());
}

// Festival's phones of a sentence as a contiguous target with unit durations (selection only
// needs the sequence).
std::vector<PhoneSegment> target_phones(const std::string& sentence) {
    std::vector<PhoneSegment> out;
    double t = 0;
    for (const auto& p : tts::phones_for(spoken(sentence))) {
        const auto n = synth::normalise_phone(p);
        if (!out.empty() && synth::is_silence(n) && synth::is_silence(out.back().label)) continue;
        out.push_back({n, t, t + 0.1});
        t += 0.1;
    }
    return out;
}

// Whether the corpus can cover the sentence without any stand-in (what `mofrag synth
// --missing error` requires).
bool synthesises(const synth::UnitDatabase& db, const std::string& sentence) {
    try {
        synth::SelectionOptions strict;
        strict.missing = synth::MissingDiphone::Error;
        synth::select_units(db, target_phones(sentence), {}, synth::SelectMethod::Greedy, strict);
        return true;
    } catch (const Error&) {
        return false;
    }
}

std::set<std::string> diphones_of(const std::vector<PhoneSegment>& p) {
    std::set<std::string> out;
    for (size_t j = 0; j + 1 < p.size(); ++j) out.insert(p[j].label + "-" + p[j + 1].label);
    return out;
}

const std::vector<std::string> kBase = {"the time is now exactly two pm", "the time is now almost one am",
                                        "the time is now just after ten past four in the morning"};
const std::vector<std::string> kCandidates = {
    "the time is now exactly two pm",  // already in the corpus: adds nothing
    "the time is now a little after quarter to nine in the afternoon",
    "the time is now almost twenty five past seven am",
    "the time is now just after half past twelve pm",
    "the time is now exactly five to eleven in the morning",
    "the time is now a little after twenty to six pm",
};

class CorpusAdd : public ::testing::Test {
protected:
    static void SetUpTestSuite() {
        root_ = new fs::path(test::temp_dir("corpus_add"));
        simulate(*root_ / "base", kBase, 5);
        auto r = test::run_command(mofrag_cmd() + " corpus build " + (*root_ / "base").string());
        ASSERT_EQ(r.exit_code, 0) << r.err;
        // A take for the error cases, recorded apart (its name clashes with the corpus's).
        simulate(*root_ / "extra", {"the time is now almost quarter past three am"}, 9);
    }
    static void TearDownTestSuite() { delete root_; }
    static fs::path base() { return *root_ / "base"; }
    static fs::path extra() { return *root_ / "extra"; }
    static fs::path* root_;
};
fs::path* CorpusAdd::root_ = nullptr;

}  // namespace

TEST_F(CorpusAdd, SuggestedTakesMakeFailingSentencesSynthesise) {
    const auto dir = copy_folder(base(), "growth");
    const auto before = synth::UnitDatabase::load(synth::database_path(dir));
    // Ground truth from Festival and selection, not from suggest: which candidates fail now,
    // and which diphones the candidates have that the corpus lacks.
    std::set<std::string> failing, lacking;
    const auto coverage = before.coverage();
    const std::set<std::pair<std::string, std::string>> had(coverage.present.begin(), coverage.present.end());
    for (const auto& s : kCandidates) {
        if (!synthesises(before, s)) failing.insert(s);
        for (const auto& d : diphones_of(target_phones(s))) {
            const auto dash = d.find('-');
            if (!had.count({d.substr(0, dash), d.substr(dash + 1)})) lacking.insert(d);
        }
    }
    ASSERT_GE(failing.size(), 3u) << "the base corpus should miss diphones of most candidates";
    EXPECT_FALSE(failing.count(kCandidates[0]));
    // The real command, strict, fails for one of them, naming a diphone (by default a stand-in
    // bridges it, with a warning).
    auto r = test::run_command(mofrag_cmd() + " synth \"" + *failing.begin() + "\" --corpus " + dir.string() +
                               " --out " + (dir.parent_path() / "out").string() + " --missing error");
    EXPECT_EQ(r.exit_code, 1) << r.out;
    EXPECT_NE(r.err.find("diphone '"), std::string::npos) << r.err;

    const auto cand = dir.parent_path() / "candidates.txt";
    write_lines(cand, kCandidates);
    const auto picks = dir.parent_path() / "picks.txt";
    r = test::run_command(mofrag_cmd() + " corpus suggest " + dir.string() + " --from " + cand.string() +
                          " --count 0 --json --out " + picks.string());
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const auto j = nlohmann::json::parse(r.out);
    EXPECT_EQ(j["before"]["diphones"].get<size_t>(), had.size());
    EXPECT_EQ(j["diphones_reachable"].get<size_t>(), had.size() + lacking.size());
    EXPECT_EQ(j["after"]["diphones"].get<size_t>(), had.size() + lacking.size());
    EXPECT_TRUE(j["missing_after"].empty());
    std::vector<std::string> prompts;
    std::set<std::string> added;
    size_t last_gain = 1000;
    for (const auto& p : j["picks"]) {
        prompts.push_back(p["text"].get<std::string>());
        EXPECT_NE(prompts.back(), kCandidates[0]) << "a sentence of the corpus adds nothing";
        const auto nd = p["new_diphones"].get<std::vector<std::string>>();
        EXPECT_LE(nd.size(), last_gain) << "greedy: gains never grow";
        last_gain = nd.size();
        for (const auto& d : nd) {
            EXPECT_TRUE(lacking.count(d)) << d << " is not a diphone the corpus lacks";
            EXPECT_TRUE(added.insert(d).second) << d << " added twice";
        }
    }
    EXPECT_EQ(added, lacking);
    EXPECT_EQ(test::read_file(picks).size() > 0, !prompts.empty());

    // Record the prompts (the simulator's takes are named take_001…, as the corpus's are).
    simulate(dir.parent_path() / "new", prompts, 11);
    std::string takes;
    for (size_t k = 0; k < prompts.size(); ++k)
        takes += " " + (dir.parent_path() / "new" / ("take_00" + std::to_string(k + 1))).string();
    r = test::run_command(mofrag_cmd() + " corpus add " + dir.string() + takes + " --json");
    EXPECT_EQ(r.exit_code, 1) << "names clash without --rename";
    r = test::run_command(mofrag_cmd() + " corpus add " + dir.string() + takes + " --rename --json");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const auto a = nlohmann::json::parse(r.out);
    EXPECT_EQ(a["takes"].size(), prompts.size());
    EXPECT_EQ(a["takes"][0]["name"], "take_001_2");
    EXPECT_EQ(a["diphones_before"].get<size_t>(), had.size());
    EXPECT_EQ(a["diphones_after"].get<size_t>(), had.size() + lacking.size());
    const auto nd = a["new_diphones"].get<std::vector<std::string>>();
    EXPECT_EQ(std::set<std::string>(nd.begin(), nd.end()), lacking);

    const auto grown = synth::UnitDatabase::load(synth::database_path(dir));
    for (const auto& s : kCandidates) EXPECT_TRUE(synthesises(grown, s)) << s;
    r = test::run_command(mofrag_cmd() + " synth \"" + *failing.begin() + "\" --corpus " + dir.string() + " --out " +
                          (dir.parent_path() / "out").string() + " --missing error");
    EXPECT_EQ(r.exit_code, 0) << r.err;

    // corpus info keeps the record of the addition.
    r = test::run_command(mofrag_cmd() + " corpus info " + dir.string() + " --json");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const auto info = nlohmann::json::parse(r.out);
    ASSERT_EQ(info["additions"].size(), 1u);
    EXPECT_EQ(info["additions"][0]["takes"].size(), prompts.size());
    EXPECT_EQ(info["additions"][0]["new_diphones"], a["new_diphones"]);

    // The incremental database equals a full build of the same folder.
    const auto full = copy_folder(dir, "growth_full");
    fs::remove(synth::database_path(full));
    r = test::run_command(mofrag_cmd() + " corpus build " + full.string());
    ASSERT_EQ(r.exit_code, 0) << r.err;
    expect_same_units(grown, synth::UnitDatabase::load(synth::database_path(full)));
}

TEST_F(CorpusAdd, CleanedTakeEqualsFullCleanBuild) {
    // Captured takes are cleaned and stabilised into the corpus's head frame as corpus build
    // does it; the extra take has no truth/, as a recorded one would not.
    const auto dir = copy_folder(base(), "clean");
    auto r = test::run_command(mofrag_cmd() + " corpus build " + dir.string() + " --source clean");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const auto take = copy_folder(extra(), "clean_take");
    fs::remove_all(take / "truth");
    // Without --source clean the corpus indexes truth motion, which a captured take lacks.
    const auto truth_corpus = copy_folder(base(), "truth");
    r = test::run_command(mofrag_cmd() + " corpus add " + truth_corpus.string() + " " + (take / "take_001").string() +
                          " --rename");
    EXPECT_EQ(r.exit_code, 1);
    EXPECT_NE(r.err.find("truth"), std::string::npos) << r.err;

    r = test::run_command(mofrag_cmd() + " corpus add " + dir.string() + " " + (take / "take_001.c3d").string() +
                          " --rename");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_TRUE(fs::exists(dir / "take_001_2.wav"));
    EXPECT_TRUE(fs::exists(dir / "take_001_2.TextGrid"));
    const auto full = copy_folder(dir, "clean_full");
    r = test::run_command(mofrag_cmd() + " corpus build " + full.string() + " --source clean");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    expect_same_units(synth::UnitDatabase::load(synth::database_path(dir)),
                      synth::UnitDatabase::load(synth::database_path(full)));
}

TEST_F(CorpusAdd, BadTakesAreOneLineAndLeaveTheFolderAlone) {
    const auto dir = copy_folder(base(), "bad");
    const auto before = snapshot(dir);
    const auto src = extra();
    auto fails = [&](const std::string& args, const std::string& says) {
        const auto r = test::run_command(mofrag_cmd() + " corpus add " + dir.string() + " " + args);
        EXPECT_EQ(r.exit_code, 1) << args << "\n" << r.out;
        EXPECT_NE(r.err.find(says), std::string::npos) << args << ": " << r.err;
        EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
        EXPECT_EQ(r.err.rfind("mofrag: ", 0), 0u) << r.err;
        EXPECT_TRUE(snapshot(dir) == before) << args << ": the corpus folder changed";
    };
    // Name clash.
    fails((src / "take_001").string(), "already has a take named take_001");
    // A take its labelling flagged.
    const auto flagged = copy_folder(src, "flagged");
    test::write_file(flagged / "take_001.label.json",
                     R"({"text": "the time is now almost quarter past three am", "score": 0.2, "flagged": true, "reason": "wrong sentence"})");
    fails((flagged / "take_001").string() + " --rename", "wrong sentence");
    // Missing TextGrid, missing take.
    const auto no_grid = copy_folder(src, "no_grid");
    fs::remove(no_grid / "take_001.TextGrid");
    fails((no_grid / "take_001.c3d").string() + " --rename", "take_001.TextGrid");
    fails((src / "nothing").string(), "nothing.c3d");
    // Corrupt C3D; corrupt TextGrid; the second of two takes bad (nothing of the first stays).
    const auto bad_c3d = copy_folder(src, "bad_c3d");
    test::write_file(bad_c3d / "take_001.c3d", "this is not a C3D file");
    fails((bad_c3d / "take_001").string() + " --rename", "take_001.c3d");
    const auto bad_grid = copy_folder(src, "bad_grid");
    test::write_file(bad_grid / "take_001.TextGrid", "File type = \"ooTextFile\"\nObject class = \"TextGrid\"\nxmin = 0\nxmax = ");
    fails((bad_grid / "take_001").string() + " --rename", "take_001.TextGrid");
    const auto bad_wav = copy_folder(src, "bad_wav");
    test::write_file(bad_wav / "take_001.wav", "RIFF\x10\0\0\0WAVEfmt ");
    fails((bad_wav / "take_001").string() + " --rename", "take_001.wav");
    fails((src / "take_001").string() + " " + (bad_c3d / "take_001").string() + " --rename", "take_001.c3d");
    // No database yet.
    const auto no_db = copy_folder(base(), "no_db");
    fs::remove(synth::database_path(no_db));
    const auto r = test::run_command(mofrag_cmd() + " corpus add " + no_db.string() + " " + (src / "take_001").string());
    EXPECT_EQ(r.exit_code, 1);
    EXPECT_NE(r.err.find("corpus build"), std::string::npos) << r.err;

    // --accept adds the flagged take, and the record says so.
    const auto ok = test::run_command(mofrag_cmd() + " corpus add " + dir.string() + " " +
                                      (flagged / "take_001").string() + " --rename --accept --json");
    ASSERT_EQ(ok.exit_code, 0) << ok.err;
    EXPECT_TRUE(nlohmann::json::parse(ok.out)["takes"][0]["flagged"].get<bool>());
    EXPECT_TRUE(fs::exists(dir / "take_001_2.label.json"));
    EXPECT_TRUE(fs::exists(dir / "truth" / "take_001_2.c3d"));
}

TEST_F(CorpusAdd, SuggestErrorsNameTheInput) {
    const auto dir = base();
    auto r = test::run_command(mofrag_cmd() + " corpus suggest " + dir.string() + " --from /nonexistent/prompts.txt");
    EXPECT_EQ(r.exit_code, 1);
    EXPECT_NE(r.err.find("/nonexistent/prompts.txt"), std::string::npos) << r.err;
    const auto empty = test::temp_dir("suggest") / "empty.txt";
    write_lines(empty, {"# nothing but a comment", "   "});
    r = test::run_command(mofrag_cmd() + " corpus suggest " + dir.string() + " --from " + empty.string());
    EXPECT_EQ(r.exit_code, 1);
    EXPECT_NE(r.err.find("no sentences"), std::string::npos) << r.err;
    const auto bad = empty.parent_path() / "bad.txt";
    write_lines(bad, {"the time is now exactly two pm", "→ ← ↑"});
    r = test::run_command(mofrag_cmd() + " corpus suggest " + dir.string() + " --from " + bad.string());
    EXPECT_EQ(r.exit_code, 1);
    EXPECT_NE(r.err.find("line 2 \"→ ← ↑\""), std::string::npos) << r.err;
    r = test::run_command(mofrag_cmd() + " corpus suggest " + dir.string());
    EXPECT_EQ(r.exit_code, 2) << r.err;
}

// A write that fails part-way (a full disk; here a file-size limit, which makes writes fail
// with EFBIG as ENOSPC would) is one line naming the file, and the corpus folder is left as
// it was: nothing staged stays behind, the database is the old one. Once with the limit
// below the first file copied, once above every take file but below the new database (the
// last file written).
TEST_F(CorpusAdd, FailingWriteLeavesTheCorpusAsItWas) {
    const auto src = extra();
    std::uintmax_t largest_take_file = 0;
    for (const auto& e : fs::directory_iterator(src))
        if (e.is_regular_file()) largest_take_file = std::max(largest_take_file, e.file_size());
    const std::uintmax_t db_size = fs::file_size(synth::database_path(base()));
    const std::uintmax_t late_kb = largest_take_file / 1024 + 2;
    ASSERT_LT(late_kb * 1024, db_size) << "the database must be the largest file for the late case";
    for (const std::uintmax_t kb : {std::uintmax_t{1}, late_kb}) {
        SCOPED_TRACE("ulimit -f " + std::to_string(kb));
        const auto dir = copy_folder(base(), "full_" + std::to_string(kb));
        const auto before = snapshot(dir);
        const auto r = test::run_command("bash -c 'ulimit -f " + std::to_string(kb) + "; exec " + mofrag_cmd() +
                                         " corpus add " + dir.string() + " " + (src / "take_001").string() + " --rename'");
        EXPECT_EQ(r.exit_code, 1) << r.out << r.err;
        EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
        EXPECT_NE(r.err.find("File too large"), std::string::npos) << r.err;
        EXPECT_TRUE(snapshot(dir) == before) << "the corpus folder changed";
        // The same add succeeds once there is room.
        const auto ok = test::run_command(mofrag_cmd() + " corpus add " + dir.string() + " " + (src / "take_001").string() +
                                          " --rename");
        EXPECT_EQ(ok.exit_code, 0) << ok.err;
    }
}

namespace {

// Relative paths of every file and folder below `dir`.
std::set<std::string> listing(const fs::path& dir) {
    std::set<std::string> out;
    for (const auto& e : fs::recursive_directory_iterator(dir)) out.insert(fs::relative(e.path(), dir).string());
    return out;
}

int database_takes(const fs::path& dir) { return synth::UnitDatabase::load(synth::database_path(dir)).take_count(); }

}  // namespace

// An add killed (SIGKILL) at each stage of its commit leaves the corpus before the add (killed
// before units.mfdb is replaced) or after it (killed after): `corpus info` and a full build of
// the folder agree, and re-running the same add then succeeds, ending where an add that was
// never interrupted ends. The test hook MOFRAG_TEST_CRASH_AT makes the add kill itself at a
// named stage.
TEST_F(CorpusAdd, KilledAddLeavesTheCorpusBeforeOrAfter) {
    const auto take = (extra() / "take_001").string();
    const auto reference = copy_folder(base(), "crash_reference");
    auto r = test::run_command(mofrag_cmd() + " corpus add " + reference.string() + " " + take + " --rename");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const int before = database_takes(base());
    ASSERT_EQ(database_takes(reference), before + 1);

    for (const char* at : {"copied", "staged", "committed", "moved"}) {
        const std::string stage = at;
        SCOPED_TRACE("killed at " + stage);
        const bool committed = stage == "committed" || stage == "moved";
        const auto dir = copy_folder(base(), "crash_" + stage);
        r = test::run_command("MOFRAG_TEST_CRASH_AT=" + stage + " " + mofrag_cmd() + " corpus add " + dir.string() +
                              " " + take + " --rename");
        ASSERT_EQ(r.exit_code, 128 + 9) << "the add was not killed: " << r.err;

        // What the database says and what a full build of the folder finds agree.
        r = test::run_command(mofrag_cmd() + " corpus info " + dir.string() + " --json");
        ASSERT_EQ(r.exit_code, 0) << r.err;
        EXPECT_EQ(nlohmann::json::parse(r.out)["takes"].get<int>(), committed ? before + 1 : before);
        const auto full = copy_folder(dir, "crash_full_" + stage);
        r = test::run_command(mofrag_cmd() + " corpus build " + full.string());
        ASSERT_EQ(r.exit_code, 0) << r.err;
        EXPECT_NE(r.err.find(committed ? "was completed" : "was rolled back"), std::string::npos) << r.err;
        expect_same_units(synth::UnitDatabase::load(synth::database_path(dir)),
                          synth::UnitDatabase::load(synth::database_path(full)));
        EXPECT_EQ(listing(full), committed ? listing(reference) : listing(base()));

        // The same add again succeeds and ends as the uninterrupted add did.
        r = test::run_command(mofrag_cmd() + " corpus add " + dir.string() + " " + take + " --rename");
        EXPECT_EQ(r.exit_code, 0) << r.err;
        if (committed) {
            EXPECT_NE(r.out.find("nothing added"), std::string::npos) << r.out;
        }
        EXPECT_EQ(database_takes(dir), before + 1);
        EXPECT_EQ(listing(dir), listing(reference));
        expect_same_units(synth::UnitDatabase::load(synth::database_path(dir)),
                          synth::UnitDatabase::load(synth::database_path(reference)));
    }
}

// A corpus that another mofrag process is writing is refused with one line naming it (exit 1),
// and the folder is left as it was; once the writer is gone the add goes ahead. The test
// process holds the corpus's lock as a running `corpus add` or `corpus build` would.
TEST_F(CorpusAdd, CorpusBeingWrittenIsRefused) {
    const auto dir = copy_folder(base(), "locked");
    const auto take = (extra() / "take_001").string();
    {
        const auto lock = replay::OutputLock::acquire(dir, "corpus", true);
        const auto before = snapshot(dir);
        for (const std::string& cmd : {"corpus add " + dir.string() + " " + take + " --rename", "corpus build " + dir.string()}) {
            SCOPED_TRACE(cmd);
            const auto r = test::run_command(mofrag_cmd() + " " + cmd);
            EXPECT_EQ(r.exit_code, 1) << r.err;
            EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
            EXPECT_NE(r.err.find("being written by another mofrag process (pid " + std::to_string(::getpid()) + ")"),
                      std::string::npos)
                << r.err;
            EXPECT_TRUE(snapshot(dir) == before) << "the corpus folder changed";
        }
    }
    const auto r = test::run_command(mofrag_cmd() + " corpus add " + dir.string() + " " + take + " --rename");
    EXPECT_EQ(r.exit_code, 0) << r.err;
    EXPECT_EQ(database_takes(dir), database_takes(base()) + 1);
    EXPECT_FALSE(fs::exists(replay::output_lock_path(dir, true))) << "the lock file stayed behind";
}

// Labels that would be indexed wrong are refused before anything is copied, with one line
// naming the TextGrid, the tier and the interval (number and times): an interval that
// overlaps the one before it, one that starts before 0 s, a phone the voice does not have.
TEST_F(CorpusAdd, BadLabelsAreRefusedNamingTheInterval) {
    const auto dir = copy_folder(base(), "bad_labels");
    const auto before = snapshot(dir);
    const auto grid = replay::read_textgrid(extra() / "take_001.TextGrid");
    const auto* phones = grid.tier("phones");
    ASSERT_NE(phones, nullptr);
    ASSERT_GE(phones->intervals.size(), 5u);
    auto with_phones = [&](const std::string& tag, const std::function<void(std::vector<Segment>&)>& change) {
        const auto src = copy_folder(extra(), "bad_labels_" + tag);
        auto g = grid;
        for (auto& t : g.tiers)
            if (t.name == "phones") change(t.intervals);
        replay::write_textgrid(src / "take_001.TextGrid", g);
        return src;
    };
    auto fails = [&](const fs::path& src, const std::vector<std::string>& says) {
        const auto r = test::run_command(mofrag_cmd() + " corpus add " + dir.string() + " " + (src / "take_001").string() +
                                         " --rename");
        EXPECT_EQ(r.exit_code, 1) << r.out;
        EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
        EXPECT_EQ(r.err.rfind("mofrag: " + (src / "take_001.TextGrid").string() + ": ", 0), 0u) << r.err;
        for (const auto& s : says) EXPECT_NE(r.err.find(s), std::string::npos) << "no \"" << s << "\" in " << r.err;
        EXPECT_TRUE(snapshot(dir) == before) << "the corpus folder changed";
    };
    // Interval 3 starts 0.01 s before interval 2 ends.
    const double end2 = phones->intervals[1].end_s;
    fails(with_phones("overlap", [&](std::vector<Segment>& v) { v[2].start_s = end2 - 0.01; }),
          {"tier \"phones\" interval 3 [" + [&] { std::ostringstream o; o << end2 - 0.01; return o.str(); }() + " s",
           "overlaps interval 2"});
    fails(with_phones("negative", [](std::vector<Segment>& v) { v[0].start_s = -0.25; }),
          {"interval 1 [-0.25 s", "before 0 s"});
    fails(with_phones("unknown", [](std::vector<Segment>& v) { v[3].label = "qq"; }),
          {"interval 4 [", "\"qq\" is not a phone"});
    // The same take with its labels as written is added.
    const auto r = test::run_command(mofrag_cmd() + " corpus add " + dir.string() + " " + (extra() / "take_001").string() +
                                     " --rename");
    EXPECT_EQ(r.exit_code, 0) << r.err;
}
