// `mofrag check` on real files through the real loopback path: a suite built from generated
// takes of the procedural rig (known expressions and head motion, tests/live/fixture.h) and
// the real facial capture sample_29__Facial-Sing.c3d, blessed with --update; then deliberate
// changes whose effect is known in advance must fail exactly the cases they touch, naming the
// marker or the tolerance.
#include <gtest/gtest.h>
#include <pugixml.hpp>

#include <chrono>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <thread>

#include "capture/session_log.h"
#include "capture/vicon_client.h"
#include "capture/vicon_server.h"
#include "check/check.h"
#include "core/error.h"
#include "replay/c3d.h"
#include "replay/layout_json.h"
#include "replay/obj.h"
#include "replay/trc.h"
#include "tests/support/test_support.h"
#include "tests/live/fixture.h"

namespace fs = std::filesystem;
using nlohmann::json;
using namespace mofrag;

namespace {

// A raw session log of `take` as `record --raw` writes it: the take served on a loopback feed,
// every packet the client received appended with its receive time.
void record_session_log(const Take& take, const fs::path& out) {
    capture::ServerOptions so;
    so.port = 0;
    so.wait_client = true;
    so.queue_frames = static_cast<int>(take.frame_count()) + 64;
    so.log = [](const std::string&) {};
    capture::ViconServer server(capture::take_script(take, "face", 1000), so);
    server.start();
    capture::SessionLogWriter writer(out, "127.0.0.1:" + std::to_string(server.port()));
    capture::ClientOptions co;
    co.port = server.port();
    co.session_log = &writer;
    co.queue_frames = 100000;
    co.log = [](const std::string&) {};
    capture::ViconClient client(co);
    client.start();
    std::int64_t got = 0;
    const auto t0 = std::chrono::steady_clock::now();
    while (got < take.frame_count() && std::chrono::steady_clock::now() - t0 < std::chrono::seconds(30))
        if (client.next()) ++got;
    client.stop();
    server.stop();
    ASSERT_EQ(got, take.frame_count());
}

struct Data {
    fs::path dir;
    fs::path suite;
    json suite_json;
    int moved_vertex = -1;
    std::string renamed_from;
    bool have_sing = false;
};

Take trimmed(Take t, std::int64_t frames) {
    if (t.frame_count() > frames) t.frames.resize(static_cast<size_t>(frames));
    t.audio.reset();
    t.analog.reset();
    t.events.clear();
    return t;
}

// The suite and its inputs, written once for every test of this file.
const Data& data() {
    static const Data d = [] {
        Data d;
        d.dir = test::temp_dir("check");
        const fs::path in = d.dir / "takes";
        fs::create_directories(in);
        const auto& rig = test::rig();
        replay::write_c3d(in / "rig_a.c3d", test::rig_take(rig, 240, 120).take);
        replay::write_trc(in / "rig_b.trc", test::rig_take(rig, 180, 120, false).take);
        replay::write_c3d(in / "rig_drop.c3d", test::rig_take(rig, 300, 120).take);
        record_session_log(test::rig_take(rig, 200, 120).take, in / "rig_session.mfl");
        // The rig as an OBJ and a layout, for the mesh-and-layout face.
        replay::write_obj(in / "face.obj", rig.neutral);
        replay::write_layout_json(in / "face_layout.json", rig.layout);
        std::set<int> bound;
        for (const auto& m : rig.layout.markers())
            if (m.vertex) bound.insert(*m.vertex);
        for (int v = static_cast<int>(rig.neutral.V.rows()) / 2; v < rig.neutral.V.rows(); ++v)
            if (!bound.count(v)) {
                d.moved_vertex = v;
                break;
            }
        json cases = json::array();
        auto face_rig = json{{"rig", "procedural"}};
        cases.push_back({{"name", "rig_a"}, {"source", "takes/rig_a.c3d"}, {"face", face_rig}});
        cases.push_back({{"name", "rig_b"}, {"source", "takes/rig_b.trc"}, {"face", face_rig}, {"method", "rbf"}});
        cases.push_back({{"name", "rig_drop"},
                         {"source", "takes/rig_drop.c3d"},
                         {"face", face_rig},
                         {"faults", {{"drop", 0.03}, {"seed", 5}}}});
        cases.push_back({{"name", "rig_session"}, {"source", "takes/rig_session.mfl"}, {"face", face_rig}});
        cases.push_back({{"name", "rig_mesh"},
                         {"source", "takes/rig_a.c3d"},
                         {"face", {{"mesh", "takes/face.obj"}, {"layout", "takes/face_layout.json"}}},
                         {"method", "bids"}});
        if (auto sing = test::shared_data("c3d/sample_29__Facial-Sing.c3d")) {
            d.have_sing = true;
            // Short copies of the real capture (each case its own file).
            const Take t = trimmed(replay::read_c3d(*sing), 800);
            replay::write_c3d(in / "sing.c3d", t);
            replay::write_c3d(in / "sing_faults.c3d", t);
            d.renamed_from = t.layout[10].name;
            cases.push_back({{"name", "sing"},
                             {"source", "takes/sing.c3d"},
                             {"pipeline", {{"stabilise", true}, {"measurement_sigma_mm", 0.5}}}});
            cases.push_back({{"name", "sing_faults"},
                             {"source", "takes/sing_faults.c3d"},
                             {"faults", {{"drop", 0.05}, {"jitter_ms", 2}, {"seed", 3}}}});
        }
        d.suite_json = {{"version", 1},
                        {"defaults", {{"tolerances", check::default_tolerances()}}},
                        {"cases", cases}};
        d.suite = d.dir / "suite.json";
        test::write_file(d.suite, d.suite_json.dump(2));
        return d;
    }();
    return d;
}

check::SuiteReport run(const fs::path& suite, bool update = false, int jobs = 2) {
    check::CheckOptions o;
    o.jobs = jobs;
    o.update = update;
    return check::run_suite(check::read_suite(suite), o);
}

std::map<std::string, const check::CaseResult*> by_name(const check::SuiteReport& r) {
    std::map<std::string, const check::CaseResult*> m;
    for (const auto& c : r.cases) m[c.name] = &c;
    return m;
}

std::set<std::string> failing(const check::SuiteReport& r) {
    std::set<std::string> s;
    for (const auto& c : r.cases)
        if (c.failed()) s.insert(c.name);
    return s;
}

std::string lines(const check::CaseResult& c) {
    std::string s = c.error;
    for (const auto& f : c.failures) s += "\n  " + f;
    return s;
}

// A copy of the blessed suite with `edit` applied, beside it (same goldens, same inputs).
fs::path edited_suite(const std::string& tag, const std::function<void(json&)>& edit) {
    json j = data().suite_json;
    edit(j);
    const fs::path p = data().dir / ("suite_" + tag + ".json");
    // The goldens are those of suite.json: spelt out, since the default is beside the suite.
    for (auto& c : j["cases"]) {
        const std::string n = c["name"];
        if (!c.contains("goldens"))
            c["goldens"] = {{"markers", "goldens/" + n + ".markers.c3d"},
                            {"mesh", "goldens/" + n + ".face.pc2"},
                            {"stats", "goldens/" + n + ".stats.json"}};
    }
    test::write_file(p, j.dump(2));
    return p;
}

json& case_json(json& suite, const std::string& name) {
    for (auto& c : suite["cases"])
        if (c["name"] == name) return c;
    throw std::runtime_error("no case " + name);
}

// The suite blessed once, then checked by a second, separate run.
const check::SuiteReport& blessed() {
    static const check::SuiteReport r = [] {
        const check::SuiteReport up = run(data().suite, true);
        for (const auto& c : up.cases) EXPECT_EQ(c.verdict, "updated") << c.name << ": " << lines(c);
        return run(data().suite);
    }();
    return r;
}

}  // namespace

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

TEST(CheckSuite, PassesAfterUpdateInASeparateRun) {
    const check::SuiteReport& r = blessed();
    EXPECT_GE(r.cases.size(), data().have_sing ? 7u : 5u);
    for (const auto& c : r.cases) EXPECT_EQ(c.verdict, "pass") << c.name << ":" << lines(c);
    EXPECT_TRUE(r.ok());
    // Faults were injected where asked: seeded drops reach the engine as missing frame numbers.
    const auto m = by_name(r);
    EXPECT_GT(m.at("rig_drop")->measured["counts"]["dropped"].get<int>(), 0);
    EXPECT_EQ(m.at("rig_a")->measured["counts"]["dropped"].get<int>(), 0);
    EXPECT_EQ(m.at("rig_a")->measured["counts"]["frames"].get<int>(), 240);
    EXPECT_EQ(m.at("rig_session")->measured["counts"]["frames"].get<int>(), 200);
}

TEST(CheckSuite, AChangedFilterSettingFailsThatCaseOnItsMarkers) {
    ASSERT_TRUE(blessed().ok());
    const auto r = run(edited_suite("filter", [](json& j) {
        case_json(j, "rig_a")["pipeline"] = {{"measurement_sigma_mm", 3.0}};
    }));
    EXPECT_EQ(failing(r), std::set<std::string>{"rig_a"});
    const auto& c = *by_name(r).at("rig_a");
    bool marker_rms = false;
    for (const auto& f : c.failures) marker_rms = marker_rms || (f.rfind("marker ", 0) == 0 && f.find(": RMS ") != std::string::npos && f.find("worst frame") != std::string::npos);
    EXPECT_TRUE(marker_rms) << lines(c);
    EXPECT_FALSE(c.outputs.dir.empty());
    EXPECT_TRUE(fs::exists(c.outputs.markers) && fs::exists(c.outputs.mesh) && fs::exists(c.outputs.stats));
}

TEST(CheckSuite, ADifferentDeformerFailsOnTheMeshOnly) {
    ASSERT_TRUE(blessed().ok());
    const auto r = run(edited_suite("method", [](json& j) { case_json(j, "rig_mesh")["method"] = "rbf"; }));
    EXPECT_EQ(failing(r), std::set<std::string>{"rig_mesh"});
    const auto& c = *by_name(r).at("rig_mesh");
    ASSERT_FALSE(c.failures.empty());
    for (const auto& f : c.failures) EXPECT_EQ(f.rfind("mesh: ", 0), 0u) << f;  // the markers are untouched
}

TEST(CheckSuite, AMarkerRenamedInTheSourceIsNamed) {
    if (!data().have_sing) GTEST_SKIP() << "shared test data not found: c3d/sample_29__Facial-Sing.c3d";
    ASSERT_TRUE(blessed().ok());
    const fs::path renamed = data().dir / "takes" / "sing_renamed.c3d";
    Take t = replay::read_c3d(data().dir / "takes" / "sing.c3d");
    t.layout[10].name = "Renamed10";
    replay::write_c3d(renamed, t);
    const auto r = run(edited_suite("rename", [](json& j) { case_json(j, "sing")["source"] = "takes/sing_renamed.c3d"; }));
    EXPECT_EQ(failing(r), std::set<std::string>{"sing"});
    const auto& c = *by_name(r).at("sing");
    bool named = false;
    for (const auto& f : c.failures)
        named = named || f == "marker " + data().renamed_from + ": in the golden, missing from the output (the output has Renamed10)";
    EXPECT_TRUE(named) << lines(c);
}

TEST(CheckSuite, FivePercentMoreDroppedFramesFailTheCount) {
    ASSERT_TRUE(blessed().ok());
    const auto r = run(edited_suite("drop", [](json& j) { case_json(j, "rig_drop")["faults"]["drop"] = 0.08; }));
    EXPECT_EQ(failing(r), std::set<std::string>{"rig_drop"});
    const auto& c = *by_name(r).at("rig_drop");
    bool dropped = false, frames = false;
    for (const auto& f : c.failures) {
        dropped = dropped || f.rfind("dropped: ", 0) == 0;
        frames = frames || f.rfind("frames: ", 0) == 0;
    }
    EXPECT_TRUE(dropped) << lines(c);
    EXPECT_TRUE(frames) << lines(c);
}

TEST(CheckSuite, AMeshVertexMovedOneMillimetreIsFoundAtThatVertex) {
    ASSERT_TRUE(blessed().ok());
    ASSERT_GE(data().moved_vertex, 0);
    Mesh m = replay::read_obj(data().dir / "takes" / "face.obj");
    m.V(data().moved_vertex, 0) += 1.0;
    replay::write_obj(data().dir / "takes" / "face_moved.obj", m);
    const auto r = run(edited_suite("vertex", [](json& j) {
        case_json(j, "rig_mesh")["face"]["mesh"] = "takes/face_moved.obj";
    }));
    EXPECT_EQ(failing(r), std::set<std::string>{"rig_mesh"});
    const auto& c = *by_name(r).at("rig_mesh");
    // The RMS line names the moved vertex as the worst one, 1 mm off in every frame (the
    // surface stretches a little with the expression, so the offset does too). The max line
    // may name a neighbour: its normal changes with the moved vertex, and at a frame where its
    // projection changes control triangle the difference can briefly exceed 1 mm.
    const std::string rms_line = "worst vertex " + std::to_string(data().moved_vertex) + " (RMS ";
    bool named = false, max_line = false;
    for (const auto& f : c.failures) {
        EXPECT_EQ(f.rfind("mesh: ", 0), 0u) << f;  // the markers are untouched
        named = named || (f.rfind("mesh: RMS ", 0) == 0 && f.find(rms_line) != std::string::npos);
        max_line = max_line || f.rfind("mesh: max ", 0) == 0;
    }
    EXPECT_TRUE(named) << "moved vertex " << data().moved_vertex << lines(c);
    EXPECT_TRUE(max_line) << lines(c);
    EXPECT_EQ(c.measured["mesh"]["worst_vertex"].get<int>(), data().moved_vertex);
    const double rms = c.measured["mesh"]["worst_vertex_rms_mm"].get<double>();
    EXPECT_GT(rms, 0.8);
    EXPECT_LT(rms, 1.25);
}

TEST(CheckCli, ExitCodeJUnitAndJsonAgree) {
    ASSERT_TRUE(blessed().ok());
    const fs::path suite = edited_suite("cli", [](json& j) { case_json(j, "rig_drop")["faults"]["drop"] = 0.08; });
    const fs::path junit = data().dir / "junit.xml", js = data().dir / "verdicts.json";
    const auto res = test::run_command(test::mofrag_binary().string() + " check " + suite.string() + " -j 2 --junit " +
                                       junit.string() + " --json " + js.string());
    EXPECT_EQ(res.exit_code, 1) << res.out << res.err;
    EXPECT_NE(res.out.find("rig_drop"), std::string::npos) << res.out;
    EXPECT_NE(res.out.find("FAIL"), std::string::npos) << res.out;
    EXPECT_NE(res.out.find("    dropped: "), std::string::npos) << res.out;

    pugi::xml_document doc;
    const pugi::xml_parse_result ok = doc.load_file(junit.c_str());
    ASSERT_TRUE(ok) << ok.description();
    const auto suites = doc.children("testsuite");
    ASSERT_EQ(std::distance(suites.begin(), suites.end()), 1);
    const pugi::xml_node ts = doc.child("testsuite");
    const json v = json::parse(test::read_file(js));
    ASSERT_EQ(ts.attribute("tests").as_int(), static_cast<int>(v["cases"].size()));
    EXPECT_EQ(ts.attribute("failures").as_int(), 1);
    std::map<std::string, std::string> xml_verdict;
    for (const pugi::xml_node tc : ts.children("testcase")) {
        EXPECT_FALSE(std::string(tc.attribute("classname").as_string()).empty());
        EXPECT_FALSE(tc.attribute("time").empty());
        const std::string name = tc.attribute("name").as_string();
        const pugi::xml_node f = tc.child("failure");
        xml_verdict[name] = f ? "fail" : "pass";
        if (f) {
            EXPECT_NE(std::string(f.attribute("message").as_string()).find("dropped: "), std::string::npos);
            EXPECT_NE(std::string(f.child_value()).find("outputs kept in"), std::string::npos);
        }
    }
    std::map<std::string, std::string> json_verdict;
    for (const auto& c : v["cases"]) json_verdict[c["name"]] = c["verdict"];
    EXPECT_EQ(xml_verdict, json_verdict);
    EXPECT_EQ(json_verdict.at("rig_drop"), "fail");
    EXPECT_EQ(v["failed"].get<int>(), 1);

    // Usage errors exit 2; a suite that passes exits 0.
    EXPECT_EQ(test::run_command(test::mofrag_binary().string() + " check " + suite.string() + " --speed warp").exit_code, 2);
    EXPECT_EQ(test::run_command(test::mofrag_binary().string() + " check " + data().suite.string()).exit_code, 0);
}

TEST(CheckCli, InitWritesOneCasePerTakeAndUpdateBlessesThem) {
    const fs::path dir = test::temp_dir("check_init");
    fs::create_directories(dir / "takes");
    replay::write_c3d(dir / "takes" / "one.c3d", test::rig_take(test::rig(), 120, 120).take);
    replay::write_trc(dir / "takes" / "two.trc", test::rig_take(test::rig(), 100, 120, false).take);
    test::write_file(dir / "takes" / "notes.txt", "not a take");
    const std::string bin = test::mofrag_binary().string();
    const fs::path suite = dir / "ci" / "suite.json";
    auto r = test::run_command(bin + " check init " + (dir / "takes").string() + " --out " + suite.string() +
                               " --rig procedural");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const json j = json::parse(test::read_file(suite));
    ASSERT_EQ(j["cases"].size(), 2u);
    EXPECT_EQ(j["cases"][0]["name"], "one");
    EXPECT_EQ(j["cases"][1]["name"], "two");
    EXPECT_EQ(j["cases"][0]["source"], "../takes/one.c3d");
    // Not blessed yet: every case says to run --update.
    r = test::run_command(bin + " check " + suite.string());
    EXPECT_EQ(r.exit_code, 1);
    EXPECT_NE(r.out.find("run mofrag check --update"), std::string::npos) << r.out;
    EXPECT_EQ(test::run_command(bin + " check " + suite.string() + " --update").exit_code, 0);
    EXPECT_TRUE(fs::exists(dir / "ci" / "goldens" / "one.face.pc2"));
    r = test::run_command(bin + " check " + suite.string() + " --speed realtime -j 2");
    EXPECT_EQ(r.exit_code, 0) << r.out << r.err;
    EXPECT_FALSE(fs::exists(dir / "ci" / "suite.out"));  // passing cases leave nothing behind
}
