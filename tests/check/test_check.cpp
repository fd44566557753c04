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


namespace {

int line_count(const std::string& s) { return static_cast<int>(std::count(s.begin(), s.end(), '\n')); }

std::set<std::string> listing(const fs::path& dir) {
    std::set<std::string> names;
    for (const auto& e : fs::directory_iterator(dir)) names.insert(e.path().filename().string());
    return names;
}

// A folder with a short take of the procedural rig and `suite.json` (one case "a" on it, the
// face given, default tolerances), blessed by a first run.
fs::path blessed_one_case(const std::string& tag, const json& face = "none") {
    const fs::path dir = test::temp_dir(tag);
    replay::write_c3d(dir / "take.c3d", test::rig_take(test::rig(), 120, 120).take);
    const json suite = {{"version", 1},
                        {"defaults", {{"tolerances", check::default_tolerances()}}},
                        {"cases", {{{"name", "a"}, {"source", "take.c3d"}, {"face", face}}}}};
    test::write_file(dir / "suite.json", suite.dump(2));
    const check::SuiteReport up = run(dir / "suite.json", true, 1);
    EXPECT_EQ(up.cases.at(0).verdict, "updated") << lines(up.cases.at(0));
    return dir;
}

}  // namespace

TEST(CheckSuiteFile, ACaseNameMustBeAPlainName) {
    const fs::path dir = test::temp_dir("check_names");
    const fs::path p = dir / "s.json";
    for (const std::string& name : std::vector<std::string>{"..", ".", "a/b", "../x", "a\\b", "tab\there",
                                                             std::string("nul\0x", 5), "del\x7f"}) {
        test::write_file(p, json{{"cases", {{{"name", name}, {"source", "x.c3d"}}}}}.dump());
        try {
            check::read_suite(p);
            ADD_FAILURE() << "no error for the name " << json(name).dump();
        } catch (const FormatError& e) {
            const std::string w = e.what();
            EXPECT_NE(w.find(p.string()), std::string::npos) << w;
            EXPECT_NE(w.find("case 0"), std::string::npos) << w;
            EXPECT_NE(w.find("plain name"), std::string::npos) << w;
            EXPECT_EQ(w.find('\n'), std::string::npos) << w;
        }
    }
    for (const std::string& name : std::vector<std::string>{"take_001", "a.b", "..a", "rehearsal 06-12"}) {
        test::write_file(p, json{{"cases", {{{"name", name}, {"source", "x.c3d"}}}}}.dump());
        EXPECT_EQ(check::read_suite(p).cases.at(0).name, name);
    }
}

// The case ".." named the suite's own folder as its output folder: a passing case removed it.
TEST(CheckCli, ACaseNamedDotDotIsRejectedAndTheSuiteFolderStays) {
    if (!fs::exists(test::mofrag_binary())) GTEST_SKIP() << "mofrag binary not built";
    const fs::path dir = test::temp_dir("check_dotdot");
    replay::write_c3d(dir / "take.c3d", test::rig_take(test::rig(), 60, 120).take);
    test::write_file(dir / "notes.txt", "the studio's notes");
    test::write_file(dir / "suite.json",
                     R"({"version":1,"cases":[{"name":"..","source":"take.c3d","goldens":null}]})");
    const auto r = test::run_command(test::mofrag_binary().string() + " check '" + (dir / "suite.json").string() + "'");
    EXPECT_EQ(r.exit_code, 1) << r.out << r.err;
    EXPECT_EQ(line_count(r.err), 1) << r.err;
    EXPECT_EQ(r.err.rfind("mofrag: ", 0), 0u) << r.err;
    EXPECT_NE(r.err.find("suite.json"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("\"..\""), std::string::npos) << r.err;
    EXPECT_EQ(listing(dir), (std::set<std::string>{"notes.txt", "suite.json", "take.c3d"}));
    EXPECT_EQ(test::read_file(dir / "notes.txt"), "the studio's notes");
}

// A symlink in the output folder is never written through, and removing a passing case's
// outputs removes the link, not what it points to.
TEST(CheckRun, SymlinksInTheOutputFolderAreNotFollowed) {
    const fs::path dir = blessed_one_case("check_links");
    const fs::path outside = test::temp_dir("check_links_outside");
    test::write_file(outside / "keep.txt", "keep");
    test::write_file(outside / "precious.c3d", "not a take");
    const fs::path out = dir / "suite.out";
    // The case's folder is a link to another folder.
    fs::create_directories(out);
    fs::create_directory_symlink(outside, out / "a");
    check::SuiteReport r = run(dir / "suite.json", false, 1);
    EXPECT_EQ(r.cases.at(0).verdict, "pass") << lines(r.cases.at(0));
    EXPECT_EQ(listing(outside), (std::set<std::string>{"keep.txt", "precious.c3d"}));
    EXPECT_TRUE(test::read_file(outside / "keep.txt") == "keep");
    EXPECT_FALSE(fs::exists(fs::symlink_status(out / "a")));
    // The case's output files are links to files elsewhere.
    fs::create_directories(out / "a");
    fs::create_symlink(outside / "precious.c3d", out / "a" / "markers.c3d");
    fs::create_symlink(outside / "keep.txt", out / "a" / "stats.json");
    r = run(dir / "suite.json", false, 1);
    EXPECT_EQ(r.cases.at(0).verdict, "pass") << lines(r.cases.at(0));
    EXPECT_TRUE(test::read_file(outside / "precious.c3d") == "not a take") << "written through the link";
    EXPECT_TRUE(test::read_file(outside / "keep.txt") == "keep") << "written through the link";
    EXPECT_FALSE(fs::exists(fs::symlink_status(out)));  // passing: nothing left behind
}

// Each golden cut to 60 % of its bytes in turn: the case fails with one line naming that
// golden (a lenient read would compare the frames left in it and pass).
TEST(CheckCompare, AGoldenThatCannotBeReadFailsItsCase) {
    const fs::path dir = blessed_one_case("check_truncated", "procedural");
    const check::SuiteReport ok = run(dir / "suite.json", false, 1);
    ASSERT_EQ(ok.cases.at(0).verdict, "pass") << lines(ok.cases.at(0));
    for (const std::string kind : {"markers", "mesh", "stats"}) {
        const fs::path golden = dir / "goldens" / (kind == "markers" ? "a.markers.c3d" : kind == "mesh" ? "a.face.pc2" : "a.stats.json");
        const std::string bytes = test::read_file(golden);
        ASSERT_GT(bytes.size(), 100u) << golden;
        test::write_file(golden, bytes.substr(0, bytes.size() * 6 / 10));
        const check::SuiteReport r = run(dir / "suite.json", false, 1);
        test::write_file(golden, bytes);
        const check::CaseResult& c = r.cases.at(0);
        EXPECT_EQ(c.verdict, "fail") << kind << lines(c);
        ASSERT_EQ(c.failures.size(), 1u) << kind << lines(c);
        EXPECT_EQ(c.failures[0].rfind(kind + ": cannot read the golden: ", 0), 0u) << c.failures[0];
        EXPECT_NE(c.failures[0].find(golden.string()), std::string::npos) << c.failures[0];
        EXPECT_EQ(c.failures[0].find('\n'), std::string::npos) << c.failures[0];
    }
}

// A case compares nothing when no golden has a tolerance and no budget applies: it fails and
// says so, in the table and in the JSON.
TEST(CheckCompare, ACaseWithNothingToCompareFailsAndSaysSo) {
    const fs::path dir = test::temp_dir("check_nothing");
    replay::write_c3d(dir / "take.c3d", test::rig_take(test::rig(), 60, 120).take);
    const json tol = check::default_tolerances();
    const json cases = {
        {{"name", "bare"}, {"source", "take.c3d"}, {"goldens", nullptr}},
        {{"name", "no_tolerances"}, {"source", "take.c3d"}},
        {{"name", "no_goldens"}, {"source", "take.c3d"}, {"goldens", nullptr}, {"tolerances", tol}},
        {{"name", "mesh_only"}, {"source", "take.c3d"}, {"tolerances", {{"mesh_max_mm", 0.1}}}},  // no face
        {{"name", "budget"}, {"source", "take.c3d"}, {"goldens", nullptr}, {"tolerances", {{"latency_p99_ms", 1e6}}}}};
    test::write_file(dir / "suite.json", json{{"version", 1}, {"cases", cases}}.dump(2));
    const check::SuiteReport r = run(dir / "suite.json", false, 2);
    const auto c = by_name(r);
    const std::map<std::string, std::string> why = {
        {"bare", "nothing to compare: no goldens and no tolerances"},
        {"no_tolerances", "nothing to compare: no tolerances (the goldens are not compared)"},
        {"no_goldens", "nothing to compare: no goldens (the tolerances have nothing to apply to)"},
        {"mesh_only", "nothing to compare: no tolerance applies to the case's goldens"}};
    for (const auto& [name, line] : why) {
        EXPECT_EQ(c.at(name)->verdict, "fail") << name << lines(*c.at(name));
        EXPECT_EQ(c.at(name)->failures, std::vector<std::string>{line}) << name << lines(*c.at(name));
    }
    EXPECT_EQ(c.at("budget")->verdict, "pass") << lines(*c.at("budget"));  // the budget is a comparison
    EXPECT_EQ(r.failed(), 4);
    EXPECT_FALSE(r.ok());
    const json j = check::to_json(r);
    EXPECT_EQ(j["failed"], 4);
    EXPECT_EQ(j["cases"][0]["verdict"], "fail");
    EXPECT_EQ(j["cases"][0]["failures"][0], why.at("bare"));
    EXPECT_NE(check::table(r).find("    " + why.at("bare")), std::string::npos) << check::table(r);
}

// A case's face may be a binding file from `mofrag bind` (resolved against the suite); it is
// the whole face, so a mesh, layout or rig beside it is an error naming the suite.
TEST(CheckSuiteFile, AFaceMayBeABindingFileAlone) {
    const fs::path dir = test::temp_dir("check_face_binding");
    const fs::path p = dir / "s.json";
    test::write_file(p, json{{"cases", {{{"name", "a"}, {"source", "x.c3d"}, {"face", {{"binding", "faces/b.json"}}}}}}}.dump());
    const check::Suite s = check::read_suite(p);
    ASSERT_EQ(s.cases.size(), 1u);
    ASSERT_TRUE(s.cases[0].face.binding);
    EXPECT_EQ(*s.cases[0].face.binding, fs::absolute(dir / "faces" / "b.json").lexically_normal());
    EXPECT_TRUE(s.cases[0].face.any());
    EXPECT_FALSE(s.cases[0].goldens.mesh.empty());  // a face: its mesh golden is compared
    for (const json& extra : {json{{"mesh", "m.obj"}, {"layout", "l.json"}}, json{{"rig", "procedural"}}}) {
        json face = extra;
        face["binding"] = "faces/b.json";
        test::write_file(p, json{{"cases", {{{"name", "a"}, {"source", "x.c3d"}, {"face", face}}}}}.dump());
        try {
            check::read_suite(p);
            ADD_FAILURE() << "no error for " << face.dump();
        } catch (const FormatError& e) {
            EXPECT_NE(std::string(e.what()).find("'binding' is the whole face"), std::string::npos) << e.what();
            EXPECT_NE(std::string(e.what()).find(p.string()), std::string::npos) << e.what();
        }
    }
}

// A take's frames keep the numbers its file stores: a C3D whose first frame is 101 comes out
// of a case numbered from 101, and a failure names the frame of the source it happened at.
TEST(CheckRun, OutputsAndFailuresUseTheSourceFrameNumbers) {
    const fs::path dir = test::temp_dir("check_numbers");
    Take take = test::rig_take(test::rig(), 40, 120, false).take;
    take.first_frame = 101;
    for (std::int64_t r = 0; r < take.frame_count(); ++r) take.frames[static_cast<size_t>(r)].index = 101 + r;
    replay::write_c3d(dir / "take.c3d", take);
    test::write_file(dir / "suite.json",
                     json{{"version", 1},
                          {"cases", {{{"name", "a"}, {"source", "take.c3d"}, {"tolerances", {{"marker_max_mm", 0.5}}}}}}}
                         .dump(2));
    const check::SuiteReport up = run(dir / "suite.json", true, 1);
    ASSERT_EQ(up.cases.at(0).verdict, "updated") << lines(up.cases.at(0));
    const fs::path golden = dir / "goldens" / "a.markers.c3d";
    Take g = replay::read_c3d(golden);
    EXPECT_EQ(g.first_frame, 101);
    EXPECT_EQ(g.frame_count(), 40);
    // Move one marker of the golden by 3 mm at source frame 117: the failure names frame 117.
    g.frames.at(117 - 101).P(2, 0) += 3.0;
    replay::write_c3d(golden, g);
    const check::SuiteReport r = run(dir / "suite.json", false, 1);
    const check::CaseResult& c = r.cases.at(0);
    ASSERT_EQ(c.verdict, "fail") << lines(c);
    ASSERT_EQ(c.failures.size(), 1u) << lines(c);
    EXPECT_NE(c.failures[0].find("at frame 117"), std::string::npos) << c.failures[0];
    EXPECT_EQ(c.measured["markers"]["worst_max"]["frame"], 117) << c.measured.dump();
}

// A case's "frames": "A:B" serves only those frames of its source take, numbered as stored.
TEST(CheckRun, ACaseFramesRangeServesOnlyThoseFrames) {
    const fs::path dir = test::temp_dir("check_range");
    Take take = test::rig_take(test::rig(), 40, 120, false).take;
    take.first_frame = 101;
    for (std::int64_t r = 0; r < take.frame_count(); ++r) take.frames[static_cast<size_t>(r)].index = 101 + r;
    replay::write_c3d(dir / "take.c3d", take);
    const json tol = {{"marker_max_mm", 0.5}};
    test::write_file(dir / "suite.json",
                     json{{"version", 1},
                          {"cases", {{{"name", "a"}, {"source", "take.c3d"}, {"frames", "110:119"}, {"tolerances", tol}}}}}
                         .dump(2));
    const check::SuiteReport up = run(dir / "suite.json", true, 1);
    ASSERT_EQ(up.cases.at(0).verdict, "updated") << lines(up.cases.at(0));
    const Take g = replay::read_c3d(dir / "goldens" / "a.markers.c3d");
    EXPECT_EQ(g.first_frame, 110);
    EXPECT_EQ(g.frame_count(), 10);
    EXPECT_EQ(up.cases.at(0).outputs.report.frames, 10);
    // A range that is not one, or outside the take, is an error naming the case.
    auto error_of = [&](const std::string& frames) {
        test::write_file(dir / "bad.json",
                         json{{"version", 1}, {"cases", {{{"name", "b"}, {"source", "take.c3d"}, {"frames", frames}}}}}.dump());
        try {
            const check::SuiteReport r = run(dir / "bad.json", true, 1);
            return r.cases.at(0).error;
        } catch (const Error& e) {
            return std::string(e.what());
        }
    };
    const std::string syntax = error_of("12-20");
    EXPECT_NE(syntax.find("'frames': '12-20' is not a frame range"), std::string::npos) << syntax;
    EXPECT_NE(syntax.find("bad.json"), std::string::npos) << syntax;
    const std::string outside = error_of("130:150");
    EXPECT_NE(outside.find("case b: 'frames' 150 is outside the take (frames 101..140)"), std::string::npos) << outside;
}
