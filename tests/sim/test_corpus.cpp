#include <gtest/gtest.h>

#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "core/error.h"
#include "replay/c3d.h"
#include "replay/layout_json.h"
#include "replay/textgrid.h"
#include "replay/wav.h"
#include "sim/corpus.h"
#include "tests/support/test_support.h"
#include "tts/festival.h"

using namespace mofrag;
using namespace mofrag::sim;
namespace fs = std::filesystem;

namespace {

std::string slurp(const std::filesystem::path& p) { return mofrag::test::read_file(p); }


std::vector<fs::path> files_under(const fs::path& dir) {
    std::vector<fs::path> out;
    for (const auto& e : fs::recursive_directory_iterator(dir))
        if (e.is_regular_file()) out.push_back(fs::relative(e.path(), dir));
    std::sort(out.begin(), out.end());
    return out;
}

const std::vector<std::string> kPrompts = {"the time is now exactly one am", "the time is now almost half past nine pm",
                                           "the time is now exactly one am"};

fs::path prompt_file(const std::vector<std::string>& lines) {
    const fs::path p = test::temp_dir("prompts") / "prompts.txt";
    std::ofstream out(p);
    out << "# prompts\n";
    for (const auto& l : lines) out << l << "\n";
    return p;
}

CorpusOptions options(const fs::path& out) {
    CorpusOptions o;
    o.out = out;
    o.text = prompt_file(kPrompts);
    o.seed = 9;
    o.threads = 2;
    return o;
}

}  // namespace

TEST(Corpus, SameSeedGivesByteIdenticalFiles) {
    const fs::path a = test::temp_dir("corpus_a"), b = test::temp_dir("corpus_b");
    write_corpus(options(a));
    CorpusOptions ob = options(b);
    ob.threads = 1;  // thread count must not matter
    write_corpus(ob);
    const auto fa = files_under(a), fb = files_under(b);
    ASSERT_EQ(fa, fb);
    for (const char* f : {"manifest.json", "layout.json", "take_001.c3d", "take_001.wav", "take_001.TextGrid",
                          "truth/take_001.c3d", "truth/take_001.weights.json", "truth/take_001.imperfections.json"})
        EXPECT_TRUE(fs::exists(a / f)) << f;
    for (const auto& f : fa) EXPECT_EQ(slurp(a / f), slurp(b / f)) << f;
    // Two takes of one sentence differ; another seed gives other files.
    EXPECT_NE(slurp(a / "take_001.c3d"), slurp(a / "take_003.c3d"));
    const fs::path c = test::temp_dir("corpus_c");
    CorpusOptions oc = options(c);
    oc.seed = 10;
    write_corpus(oc);
    EXPECT_NE(slurp(a / "take_002.c3d"), slurp(c / "take_002.c3d"));
}

TEST(Corpus, FilesReadBackAndAgreeWithFestival) {
    const fs::path dir = test::temp_dir("corpus_read");
    CorpusSummary s = write_corpus(options(dir));
    ASSERT_EQ(s.takes, 3);
    const auto manifest = nlohmann::json::parse(slurp(dir / "manifest.json"));
    ASSERT_EQ(manifest["takes"].size(), 3u);
    const MarkerLayout layout = replay::read_layout_json(dir / "layout.json");
    ASSERT_EQ(layout.size(), 73);
    EXPECT_EQ(layout.indices_in(MarkerGroup::Jig).size(), 7u);
    EXPECT_GE(layout.indices_in(MarkerGroup::LipLower).size(), 8u);
    for (int k = 0; k < 3; ++k) {
        const auto& tj = manifest["takes"][static_cast<size_t>(k)];
        const std::string name = tj["name"];
        Take cap = replay::read_c3d(dir / (name + ".c3d"));
        Take truth = replay::read_c3d(dir / "truth" / (name + ".c3d"));
        EXPECT_EQ(cap.frame_count(), tj["frames"].get<std::int64_t>());
        EXPECT_EQ(cap.layout.names(), layout.names());
        EXPECT_DOUBLE_EQ(cap.rate_hz, 120);
        // Festival directly, at the rate the manifest says this take was spoken at.
        tts::SpeakOptions so;
        so.duration_stretch = tj["style"]["duration_stretch"];
        const tts::Utterance u = tts::speak(tj["spoken_text"].get<std::string>(), so);
        const auto grid = replay::read_textgrid(dir / (name + ".TextGrid"));
        const auto* phones = grid.tier("phones");
        ASSERT_TRUE(phones);
        std::vector<Segment> labelled;
        for (const auto& i : phones->intervals)
            if (!i.label.empty()) labelled.push_back(i);
        ASSERT_EQ(labelled.size(), u.phones.size()) << name;
        for (size_t i = 0; i < u.phones.size(); ++i) {
            EXPECT_EQ(labelled[i].label, u.phones[i].label);
            EXPECT_NEAR(labelled[i].end_s, u.phones[i].end_s, 1e-6);
        }
        Audio wav = replay::read_wav(dir / (name + ".wav"));
        EXPECT_EQ(wav.samples.size(), u.audio.samples.size());
        // Truth jig rigid in the file too (float storage: ~1e-5 mm).
        const auto jig = truth.layout.indices_in(MarkerGroup::Jig);
        for (const auto& f : truth.frames)
            for (int j : jig) EXPECT_LT((f.P.row(j) - truth.frames[0].P.row(j)).norm(), 1e-3);
        const auto weights = nlohmann::json::parse(slurp(dir / "truth" / (name + ".weights.json")));
        EXPECT_EQ(weights["weights"].size(), static_cast<size_t>(truth.frame_count()));
    }
}

TEST(Corpus, CommandLine) {
    const fs::path bin = test::mofrag_binary();
    if (!fs::exists(bin)) GTEST_SKIP() << "mofrag binary not built: " << bin;
    const fs::path dir = test::temp_dir("corpus_cli");
    const fs::path prompts = prompt_file({"the time is now exactly two pm"});
    auto ok = test::run_command(bin.string() + " simulate --out " + (dir / "c").string() + " --text " + prompts.string() + " --json");
    ASSERT_EQ(ok.exit_code, 0) << ok.err;
    auto j = nlohmann::json::parse(ok.out);
    EXPECT_EQ(j["takes"], 1);
    EXPECT_EQ(j["markers"], 73);
    auto zero = test::run_command(bin.string() + " simulate --out " + (dir / "d").string() + " --sentences 0");
    EXPECT_EQ(zero.exit_code, 2) << zero.err;
    auto rig = test::run_command(bin.string() + " simulate --out " + (dir / "e").string() + " --rig /nonexistent/rig");
    EXPECT_EQ(rig.exit_code, 1);
    EXPECT_NE(rig.err.find("/nonexistent/rig"), std::string::npos) << rig.err;
    const fs::path bad = prompt_file({"the time is now exactly two pm", "   ...   "});
    auto speak = test::run_command(bin.string() + " simulate --out " + (dir / "f").string() + " --text " + bad.string());
    EXPECT_EQ(speak.exit_code, 1);
    EXPECT_NE(speak.err.find("cannot speak"), std::string::npos) << speak.err;
    EXPECT_EQ(std::count(speak.err.begin(), speak.err.end(), '\n'), 1) << speak.err;
    EXPECT_FALSE(fs::exists(dir / "f")) << "a prompt Festival cannot speak left an output folder behind";
}

// A prompts file saved in Latin-1 (a byte that is not UTF-8) or with a line far longer than a
// prompt is one line naming the file, the line and the byte, and no output folder is made.
TEST(Corpus, BadPromptsFileNamesTheLineAndLeavesNothing) {
    const fs::path bin = test::mofrag_binary();
    if (!fs::exists(bin)) GTEST_SKIP() << "mofrag binary not built: " << bin;
    const fs::path dir = test::temp_dir("corpus_bad_prompts");
    test::write_file(dir / "latin1.txt", "the time is now exactly two pm\nthe caf\xE9 is open\n");
    auto r = test::run_command(bin.string() + " simulate --out " + (dir / "out").string() + " --text " +
                               (dir / "latin1.txt").string());
    EXPECT_EQ(r.exit_code, 1) << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    EXPECT_EQ(r.err.rfind("mofrag: " + (dir / "latin1.txt").string() + ": byte 38: line 2:", 0), 0u) << r.err;
    EXPECT_NE(r.err.find("0xE9"), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(dir / "out"));
    std::string line;
    while (line.size() < 180000) line += "the time is now ten past four ";
    test::write_file(dir / "long.txt", "the time is now exactly two pm\n" + line + "\n");
    r = test::run_command(bin.string() + " simulate --out " + (dir / "out").string() + " --text " +
                          (dir / "long.txt").string());
    EXPECT_EQ(r.exit_code, 1) << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    EXPECT_NE(r.err.find("long.txt: byte 31: line 2:"), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(dir / "out"));
}
