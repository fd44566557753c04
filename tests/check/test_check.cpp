// `mofrag check` on real files through the real loopback path: the suite file, and one case
// served unpaced and in real time.
#include "tests/check/suite_fixture.h"

using namespace mofrag;
using namespace mofrag::test::check_suite;
namespace fs = std::filesystem;
using nlohmann::json;

TEST(CheckSuiteFile, BadSuitesSayWhatAndWhere) {
    const fs::path dir = test::temp_dir("check_bad");
    auto expect_error = [&](const json& j, const std::string& needle) {
        const fs::path p = dir / "s.json";
        test::write_file(p, j.dump());
        try {
            check::read_suite(p);
            ADD_FAILURE() << "no error for " << j.dump();
        } catch (const FormatError& e) {
            EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
            EXPECT_NE(std::string(e.what()).find(p.string()), std::string::npos) << e.what();
        }
    };
    expect_error({{"cases", json::array()}}, "non-empty list");
    expect_error({{"cases", {{{"name", "a"}}}}}, "needs a 'source'");
    expect_error({{"cases", {{{"name", "a"}, {"source", "x.c3d"}, {"tolerances", {{"marker_rsm_mm", 1}}}}}}},
                 "unknown key 'marker_rsm_mm'");
    expect_error({{"cases", {{{"name", "a"}, {"source", "x.c3d"}, {"method", "splines"}}}}}, "'method' must be");
    expect_error({{"cases", {{{"name", "a"}, {"source", "x.c3d"}}, {{"name", "a"}, {"source", "y.c3d"}}}}},
                 "a second case named 'a'");
    expect_error({{"cases", {{{"name", "a"}, {"source", "x.c3d"}, {"faults", {{"drop", 1.5}}}}}}}, "'drop'");
    // A good one: paths resolve against the suite, defaults merge, goldens default beside it.
    const fs::path p = dir / "ok.json";
    test::write_file(p, json{{"defaults", {{"tolerances", {{"frames", 0}}}, {"pipeline", {{"filter", false}}}}},
                             {"cases", {{{"name", "a"}, {"source", "in/x.c3d"}, {"pipeline", {{"jig", "r1,r2,r3"}}}}}}}
                            .dump());
    const check::Suite s = check::read_suite(p);
    ASSERT_EQ(s.cases.size(), 1u);
    EXPECT_EQ(s.cases[0].source, fs::absolute(dir / "in/x.c3d").lexically_normal());
    EXPECT_FALSE(s.cases[0].engine.pipeline.filter);
    EXPECT_EQ(s.cases[0].jig, (std::vector<std::string>{"r1", "r2", "r3"}));
    EXPECT_EQ(s.cases[0].tolerances.frames, 0);
    EXPECT_FALSE(s.cases[0].tolerances.marker_rms_mm.has_value());
    EXPECT_EQ(s.cases[0].goldens.markers, fs::absolute(dir / "goldens/a.markers.c3d").lexically_normal());
    EXPECT_TRUE(s.cases[0].goldens.mesh.empty());  // no face
    // null leaves one golden out; the defaults merge key by key.
    test::write_file(p, json{{"defaults", {{"face", "procedural"}, {"faults", {{"seed", 9}}}}},
                             {"cases",
                              {{{"name", "b"},
                                {"source", "x.mfl"},
                                {"faults", {{"drop", 0.1}}},
                                {"goldens", {{"stats", nullptr}, {"mesh", "m/b.pc2"}}},
                                {"tolerances", {{"latency_p99_ms", 5}}}}}}}
                            .dump());
    const check::Case b = check::read_suite(p).cases.at(0);
    EXPECT_EQ(b.face.rig, "procedural");
    EXPECT_EQ(b.faults.seed, 9u);
    EXPECT_EQ(b.faults.drop_probability, 0.1);
    EXPECT_TRUE(b.goldens.stats.empty());
    EXPECT_EQ(b.goldens.mesh, fs::absolute(dir / "m/b.pc2").lexically_normal());
    EXPECT_EQ(b.goldens.markers, fs::absolute(dir / "goldens/b.markers.c3d").lexically_normal());
    EXPECT_EQ(b.tolerances.latency_p99_ms, 5.0);
}

TEST(CheckRun, MaxSpeedAndRealtimeGiveBitIdenticalOutputs) {
    const check::Suite s = check::read_suite(data().suite);
    const check::Case* c = nullptr;
    for (const auto& k : s.cases)
        if (k.name == "rig_b") c = &k;
    ASSERT_NE(c, nullptr);
    const fs::path out = test::temp_dir("check_speed");
    const check::CaseOutputs fast = check::run_case(*c, check::Speed::Max, out / "max");
    const check::CaseOutputs real = check::run_case(*c, check::Speed::Realtime, out / "realtime");
    std::cout << "[ measured ] 180 frames at 120 Hz: max " << fast.seconds << " s, realtime " << real.seconds << " s\n";
    EXPECT_EQ(fast.report.frames, 180);
    EXPECT_EQ(real.report.frames, 180);
    ASSERT_FALSE(fast.mesh.empty());
    const std::string a = test::read_file(fast.markers), b = test::read_file(real.markers);
    EXPECT_FALSE(a.empty());
    EXPECT_TRUE(a == b) << "stabilised markers differ between --speed max and realtime";
    const std::string pa = test::read_file(fast.mesh), pb = test::read_file(real.mesh);
    EXPECT_FALSE(pa.empty());
    EXPECT_TRUE(pa == pb) << "deformed face differs between --speed max and realtime";
    // Realtime is paced: 180 frames at 120 Hz take at least 1.5 s of feed.
    EXPECT_GE(real.seconds, 1.4);
}

