// `corpus coverage` and the general sentence set: the diphone coverage of running text the
// sets were not chosen from (a public-domain book, tests/data/heldout_text), through Festival.
#include <gtest/gtest.h>

#include <algorithm>
#include <iostream>
#include <nlohmann/json.hpp>

#include "replay/textgrid.h"
#include "tests/support/test_support.h"

namespace fs = std::filesystem;
using namespace mofrag;

namespace {

std::string mofrag_cmd() { return test::mofrag_binary().string(); }

std::vector<std::string> labelled_words(const fs::path& textgrid) {
    std::vector<std::string> out;
    const auto grid = replay::read_textgrid(textgrid);
    if (const auto* tier = grid.tier("words"))
        for (const auto& i : tier->intervals)
            if (!i.label.empty() && i.label != "pau") out.push_back(i.label);
    return out;
}

}  // namespace

namespace {

fs::path heldout_text() { return test::source_dir() / "tests" / "data" / "heldout_text" / "alice_chapter1_opening.txt"; }

// The general set (the 720 Harvard sentences) covers running text it was not chosen from:
// at least 95% of the diphone tokens of a public-domain book's opening.
TEST(CorpusCoverage, GeneralSetCoversHeldOutRunningText) {
    auto r = test::run_command(mofrag_cmd() + " corpus coverage --set general --text " + heldout_text().string() + " --json");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const auto g = nlohmann::json::parse(r.out);
    std::cout << "[ measure  ] general set on held-out text: " << g["covered_tokens"] << "/" << g["diphone_tokens"]
              << " diphone tokens (" << 100 * g["token_share"].get<double>() << " %), " << g["covered_types"] << "/"
              << g["diphone_types"] << " distinct, " << g["sentences"] << " sentences\n";
    EXPECT_GT(g["sentences"].get<int>(), 20);
    EXPECT_GT(g["diphone_tokens"].get<int>(), 1500);
    EXPECT_GE(g["token_share"].get<double>(), 0.95);
    // Counted per occurrence: the shares agree with the missing list.
    int missing = 0;
    for (const auto& m : g["missing"]) missing += m["count"].get<int>();
    EXPECT_EQ(missing, g["diphone_tokens"].get<int>() - g["covered_tokens"].get<int>());
}

// A corpus folder's coverage of a text made of its own sentences is complete; bad input is one line.
TEST(CorpusCoverage, OwnSentencesAreFullyCoveredAndBadInputIsOneLine) {
    const auto dir = test::temp_dir("coverage_own");
    test::write_file(dir / "p.txt", "the birch canoe slid on the smooth planks\nglue the sheet to the dark blue background\n");
    auto r = test::run_command(mofrag_cmd() + " simulate --out " + (dir / "c").string() + " --text " + (dir / "p.txt").string() +
                               " --seed 2");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    test::write_file(dir / "own.txt", "the birch canoe slid on the smooth planks\n\nglue the sheet to the dark blue background\n");
    r = test::run_command(mofrag_cmd() + " corpus coverage " + (dir / "c").string() + " --text " + (dir / "own.txt").string() + " --json");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const auto j = nlohmann::json::parse(r.out);
    EXPECT_EQ(j["sentences"], 2);
    EXPECT_DOUBLE_EQ(j["token_share"].get<double>(), 1.0) << r.out;
    r = test::run_command(mofrag_cmd() + " corpus coverage " + (dir / "c").string() + " --text " + (dir / "absent.txt").string());
    EXPECT_EQ(r.exit_code, 1);
    EXPECT_NE(r.err.find("absent.txt: no such text file"), std::string::npos) << r.err;
    r = test::run_command(mofrag_cmd() + " corpus coverage --set nope --text " + (dir / "own.txt").string());
    EXPECT_EQ(r.exit_code, 2) << r.err;
}

// `simulate --set general` records the Harvard sentences in their published order.
TEST(CorpusCoverage, SimulateGeneralSetRecordsTheHarvardSentences) {
    const auto dir = test::temp_dir("sim_general");
    auto r = test::run_command(mofrag_cmd() + " simulate --set general --sentences 3 --out " + (dir / "g").string() + " --json");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const auto j = nlohmann::json::parse(r.out);
    EXPECT_EQ(j["takes"], 3);
    const auto manifest = nlohmann::json::parse(test::read_file(dir / "g" / "manifest.json"));
    EXPECT_EQ(manifest["source"], "IEEE Harvard sentences");
    const auto words = labelled_words(dir / "g" / "take_001.TextGrid");
    const std::vector<std::string> expect{"the", "birch", "canoe", "slid", "on", "the", "smooth", "planks"};
    EXPECT_EQ(words, expect);
    r = test::run_command(mofrag_cmd() + " simulate --set general --sentences 721 --out " + (dir / "h").string());
    EXPECT_EQ(r.exit_code, 2) << r.err;
    EXPECT_NE(r.err.find("1..720"), std::string::npos) << r.err;
}

}  // namespace

namespace {

// Leave-one-sentence-out over 200 sentences of the general set: concatenation with Viterbi
// selection beats both interpolation baselines (viseme keyframes, dominance) on the lips'
// error (LVE) and the shape of the motion (DTW); greedy beats them on DTW. (Over all 720:
// greedy 2.91, Viterbi 2.41 against viseme 3.17 and dominance 3.08 mm LVE RMS.)
TEST(CorpusCoverage, GeneralCorpusSynthesisBeatsTheBaselinesLeavingOneOut) {
    const auto dir = test::temp_dir("general_loo");
    auto r = test::run_command(mofrag_cmd() + " simulate --set general --sentences 200 --out " + (dir / "g").string());
    ASSERT_EQ(r.exit_code, 0) << r.err;
    r = test::run_command(mofrag_cmd() + " corpus build " + (dir / "g").string());
    ASSERT_EQ(r.exit_code, 0) << r.err;
    r = test::run_command(mofrag_cmd() + " eval synth --corpus " + (dir / "g").string() + " --holdout all --json");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const auto j = nlohmann::json::parse(r.out);
    ASSERT_EQ(j["holdouts"], 200) << r.out;
    const auto& m = j["methods"];
    for (const char* k : {"greedy", "viterbi", "viseme", "dominance"})
        std::cout << "[ measure  ] general LOO " << k << ": LVE rms " << m[k]["lve_rms_mm"] << " mm, DTW " << m[k]["dtw_mm"] << " mm\n";
    const double baseline_lve = std::min(m["viseme"]["lve_rms_mm"].get<double>(), m["dominance"]["lve_rms_mm"].get<double>());
    const double baseline_dtw = std::min(m["viseme"]["dtw_mm"].get<double>(), m["dominance"]["dtw_mm"].get<double>());
    EXPECT_LT(m["viterbi"]["lve_rms_mm"].get<double>(), baseline_lve);
    EXPECT_LT(m["viterbi"]["dtw_mm"].get<double>(), baseline_dtw);
    EXPECT_LT(m["greedy"]["dtw_mm"].get<double>(), baseline_dtw);
}

}  // namespace
