#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <iostream>

#include <nlohmann/json.hpp>

#include "replay/c3d.h"
#include "replay/textgrid.h"
#include "replay/wav.h"
#include "synth/corpus_io.h"
#include "synth/unit_database.h"
#include "tts/festival.h"
#include "tests/support/test_support.h"

using namespace mofrag;
namespace fs = std::filesystem;

namespace {

std::string mofrag_cmd() { return test::mofrag_binary().string(); }

}  // namespace

TEST(SynthCli, EmptyCorpusIsOneClearError) {
    const auto dir = test::temp_dir("empty");
    const auto r = test::run_command(mofrag_cmd() + " corpus build " + dir.string());
    EXPECT_EQ(r.exit_code, 1) << r.err;
    EXPECT_NE(r.err.find("the corpus is empty"), std::string::npos) << r.err;
}

TEST(SynthCli, TextGridLongerThanTakeIsNamed) {
    const auto dir = test::temp_dir("mismatch");
    Take t;
    t.layout = MarkerLayout::from_names({"a", "b", "c"});
    t.rate_hz = 100;
    for (int n = 0; n < 100; ++n) {
        MarkerFrame f(3);
        f.index = n;
        for (int i = 0; i < 3; ++i) f.set(i, Eigen::Vector3d(i, n * 0.1, 0));
        t.frames.push_back(f);
    }
    replay::write_c3d(dir / "bad.c3d", t);
    // 1 s of motion, 2.5 s of labels.
    const std::vector<PhoneSegment> phones{{"pau", 0, 0.5}, {"m", 0.5, 2.0}, {"pau", 2.0, 2.5}};
    replay::write_textgrid(dir / "bad.TextGrid", replay::textgrid_from_segments(phones, {{"m", 0.5, 2.0}}, 2.5));
    const auto r = test::run_command(mofrag_cmd() + " corpus build " + dir.string());
    EXPECT_EQ(r.exit_code, 1) << r.err;
    EXPECT_NE(r.err.find("bad"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("does not match"), std::string::npos) << r.err;
}

TEST(SynthCli, BuiltInCorpusEndToEnd) {
    // A small built-in corpus (every word of the grammar, not every diphone), its database,
    // one new sentence through Festival, the outputs.
    const auto dir = test::temp_dir("corpus");
    const auto prompts = test::temp_dir("prompts") / "prompts.txt";
    {
        std::ofstream p(prompts);
        for (const char* s : {"the time is now exactly five past one in the morning",
                              "the time is now just after ten past two in the afternoon",
                              "the time is now a little after quarter past three am",
                              "the time is now almost twenty past four pm",
                              "the time is now exactly twenty five past five in the morning",
                              "the time is now almost half past six pm",
                              "the time is now just after twenty five to seven am",
                              "the time is now a little after twenty to eight in the afternoon",
                              "the time is now exactly quarter to nine pm", "the time is now almost ten to ten am",
                              "the time is now just after five to eleven in the morning",
                              "the time is now a little after twelve pm"})
            p << s << '\n';
    }
    auto r = test::run_command(mofrag_cmd() + " simulate --out " + dir.string() + " --text " + prompts.string() +
                               " --seed 3");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    r = test::run_command(mofrag_cmd() + " corpus build " + dir.string() + " --json");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_TRUE(fs::exists(dir / "units.mfdb"));
    const auto out = test::temp_dir("out");
    r = test::run_command(mofrag_cmd() + " synth \"the time is now almost five to three pm\" --corpus " + dir.string() +
                          " --out " + out.string() + " --missing fallback --select viterbi --json");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    for (const char* f : {"synth.c3d", "synth.wav", "synth.TextGrid", "synth.units.json"})
        EXPECT_TRUE(fs::exists(out / f)) << f;
    const Take motion = replay::read_c3d(out / "synth.c3d");
    const Audio audio = replay::read_wav(out / "synth.wav");
    ASSERT_GT(motion.frame_count(), 10);
    // Festival's audio and the motion last equally long, to one frame.
    EXPECT_LE(std::abs(motion.duration_s() - audio.duration_s()), 1.0 / motion.rate_hz);
    const auto grid = replay::read_textgrid(out / "synth.TextGrid");
    EXPECT_NE(grid.tier("phones"), nullptr);
    EXPECT_NE(grid.tier("units"), nullptr);
    // By default a missing unit never stops the synthesis: each stand-in is a warning.
    r = test::run_command(mofrag_cmd() + " synth \"the time is now exactly twelve am\" --corpus " + dir.string() +
                          " --out " + out.string());
    EXPECT_EQ(r.exit_code, 0) << r.err;
}

namespace {

// A two-take built-in corpus: "exactly" and "one a.m." are in it, "exactly one" is not.
fs::path two_take_corpus(const std::string& name) {
    const auto dir = test::temp_dir(name);
    {
        std::ofstream p(dir / "prompts.txt");
        p << "the time is now exactly two pm\nthe time is now almost one am\n";
    }
    const auto r = test::run_command(mofrag_cmd() + " simulate --out " + (dir / "corpus").string() + " --text " +
                                     (dir / "prompts.txt").string() + " --seed 5");
    EXPECT_EQ(r.exit_code, 0) << r.err;
    return dir / "corpus";
}

std::vector<std::string> labelled_phones(const fs::path& textgrid) {
    std::vector<std::string> out;
    const auto grid = replay::read_textgrid(textgrid);
    if (const auto* tier = grid.tier("phones"))
        for (const auto& i : tier->intervals)
            if (!i.label.empty()) out.push_back(i.label);
    return out;
}

}  // namespace

TEST(SynthCli, CleanedTakesLandInTheTruthHeadFrame) {
    // corpus build --source clean cleans and stabilises the raw capture; every take must come
    // out in the head frame of truth/NAME.c3d (the actor's motion before capture errors).
    const auto dir = two_take_corpus("clean_frame");
    const auto r = test::run_command(mofrag_cmd() + " corpus build " + dir.string() + " --source clean");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const auto db = synth::UnitDatabase::load(synth::database_path(dir));
    ASSERT_EQ(db.take_count(), 2);
    for (const auto& t : db.takes()) {
        Take truth = replay::read_c3d(dir / "truth" / (t.name + ".c3d"));
        reorder_markers(truth, db.layout());
        const Eigen::MatrixXd T = synth::take_matrix(truth);
        ASSERT_EQ(T.cols(), t.X.cols());
        const auto n = std::min(T.rows(), t.X.rows());
        ASSERT_GT(n, 100);
        const double rms = std::sqrt((t.X.topRows(n) - T.topRows(n)).squaredNorm() / static_cast<double>(n * db.layout().size()));
        // 0.3 mm capture noise, spikes, swaps and gaps, cleaned: well below a millimetre;
        // a take left in its own reference pose's frame is off by several.
        EXPECT_LT(rms, 0.5) << t.name;
    }
}

TEST(SynthCli, MissingDiphoneIsNamedAndTheFallbackBridgesIt) {
    const auto dir = two_take_corpus("missing_diphone");
    auto r = test::run_command(mofrag_cmd() + " corpus build " + dir.string());
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const auto out = test::temp_dir("missing_out");
    const std::string text = "the time is now exactly one am";
    r = test::run_command(mofrag_cmd() + " synth \"" + text + "\" --corpus " + dir.string() + " --out " + out.string() +
                          " --missing error");
    EXPECT_EQ(r.exit_code, 1) << r.err;
    EXPECT_NE(r.err.find("leave out --missing error"), std::string::npos) << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    const auto at = r.err.find("diphone '");
    ASSERT_NE(at, std::string::npos) << r.err;
    const auto b = at + 9, e = r.err.find('\'', b);
    ASSERT_NE(e, std::string::npos) << r.err;
    const std::string named = r.err.substr(b, e - b);
    const auto dash = named.find('-');
    ASSERT_NE(dash, std::string::npos) << named;
    const std::pair<std::string, std::string> pair{named.substr(0, dash), named.substr(dash + 1)};
    // Named correctly: no take has it, Festival's phones for the text do.
    for (const char* take : {"take_001", "take_002"}) {
        const auto p = labelled_phones(dir / (std::string(take) + ".TextGrid"));
        ASSERT_FALSE(p.empty()) << take;
        for (size_t i = 1; i < p.size(); ++i) EXPECT_FALSE(p[i - 1] == pair.first && p[i] == pair.second) << take;
    }
    const auto target = tts::phones_for("the time is now exactly one a.m.");
    bool in_target = false;
    for (size_t i = 1; i < target.size(); ++i) in_target |= target[i - 1] == pair.first && target[i] == pair.second;
    EXPECT_TRUE(in_target) << named;
    // The fallback (the default) synthesises it, audio and motion of equal length, and says
    // which diphone had a stand-in, in the warning and in the JSON.
    for (const char* select : {"greedy", "viterbi"}) {
        r = test::run_command(mofrag_cmd() + " synth \"" + text + "\" --corpus " + dir.string() + " --out " +
                              out.string() + " --json --select " + select);
        ASSERT_EQ(r.exit_code, 0) << select << ": " << r.err;
        EXPECT_NE(r.err.find("warning: no diphone '" + named + "'"), std::string::npos) << r.err;
        const auto j = nlohmann::json::parse(r.out);
        bool listed = false;
        for (const auto& s : j["outputs"][0]["stand_ins"]) listed |= s["kind"] == "diphone" && s["missing"] == named;
        EXPECT_TRUE(listed) << r.out;
        const Take motion = replay::read_c3d(out / "synth.c3d");
        const Audio audio = replay::read_wav(out / "synth.wav");
        EXPECT_LE(std::abs(motion.duration_s() - audio.duration_s()), 1.0 / motion.rate_hz) << select;
    }
}

namespace {

std::vector<std::string> entries(const fs::path& dir) {
    std::vector<std::string> out;
    if (fs::is_directory(dir))
        for (const auto& e : fs::directory_iterator(dir)) out.push_back(e.path().filename().string());
    std::sort(out.begin(), out.end());
    return out;
}

}  // namespace

TEST(SynthCli, InvalidUtf8IsRejectedBeforeAnythingIsWritten) {
    // The corpus can speak the sentence; a Latin-1 byte in it used to reach Festival (which
    // dropped it) and then fail the JSON writer, leaving the other files and an empty
    // synth.units.json behind.
    const auto dir = two_take_corpus("utf8");
    auto r = test::run_command(mofrag_cmd() + " corpus build " + dir.string());
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const auto out = test::temp_dir("utf8_out") / "out";
    r = test::run_command(mofrag_cmd() + " synth \"the time is now exactly two pm \xE9\" --corpus " + dir.string() +
                          " --out " + out.string());
    EXPECT_EQ(r.exit_code, 2) << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    EXPECT_NE(r.err.find("UTF-8"), std::string::npos) << r.err;
    EXPECT_EQ(entries(out), std::vector<std::string>{}) << r.err;

    const auto texts = out.parent_path() / "texts.txt";
    {
        std::ofstream t(texts);
        t << "the time is now exactly two pm\nthe time is now almost one am \xE9\n";
    }
    r = test::run_command(mofrag_cmd() + " synth --text-file " + texts.string() + " --corpus " + dir.string() +
                          " --out " + out.string());
    EXPECT_EQ(r.exit_code, 1) << r.err;
    EXPECT_NE(r.err.find("texts.txt"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("line 2"), std::string::npos) << r.err;
    EXPECT_EQ(entries(out), std::vector<std::string>{}) << r.err;

    // Accented letters are spoken (folded) with a warning naming the word.
    r = test::run_command(mofrag_cmd() + " synth \"the time is now exactly tw\xC3\xB3 pm\" --corpus " + dir.string() +
                          " --out " + out.string());
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_NE(r.err.find("warning: \"tw\xC3\xB3\" is spoken as \"two\""), std::string::npos) << r.err;
    EXPECT_EQ(entries(out), (std::vector<std::string>{"synth.TextGrid", "synth.c3d", "synth.units.json", "synth.wav"}));
}

TEST(SynthCli, OutputsAreAllOrNothing) {
    // A folder where synth.units.json should go stops the write: no file of the output lands
    // in OUT_DIR (the old ones stay as they were), no temporary folder is left.
    const auto dir = two_take_corpus("atomic");
    auto r = test::run_command(mofrag_cmd() + " corpus build " + dir.string());
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const auto out = test::temp_dir("atomic_out");
    fs::create_directories(out / "synth.units.json");
    { std::ofstream(out / "synth.c3d") << "old"; }
    r = test::run_command(mofrag_cmd() + " synth \"the time is now exactly two pm\" --corpus " + dir.string() +
                          " --out " + out.string());
    EXPECT_EQ(r.exit_code, 1) << r.err;
    EXPECT_NE(r.err.find("synth.units.json"), std::string::npos) << r.err;
    EXPECT_EQ(entries(out), (std::vector<std::string>{"synth.c3d", "synth.units.json"}));
    std::ifstream old(out / "synth.c3d");
    std::string content;
    std::getline(old, content);
    EXPECT_EQ(content, "old");
}
