#include <gtest/gtest.h>

#include <fstream>

#include "replay/c3d.h"
#include "replay/textgrid.h"
#include "replay/wav.h"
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
    // A small built-in corpus, its database, one new sentence through Festival, the outputs.
    const auto dir = test::temp_dir("corpus");
    auto r = test::run_command(mofrag_cmd() + " simulate --out " + dir.string() + " --sentences 16 --seed 3");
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
    // Without the fallback a missing diphone is named, or the sentence synthesises.
    r = test::run_command(mofrag_cmd() + " synth \"the time is now exactly twelve am\" --corpus " + dir.string() +
                          " --out " + out.string());
    if (r.exit_code != 0) {
        EXPECT_NE(r.err.find("diphone '"), std::string::npos) << r.err;
    }
}
