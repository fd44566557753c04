// `mofrag check` end to end (slow: every test blesses the suite once in its own process): the
// suite passes after --update in a separate run; then deliberate changes whose effect is known
// in advance must fail exactly the cases they touch, naming the marker or the tolerance; the
// CLI's exit code, JUnit XML (read back with pugixml) and JSON verdicts agree.
#include <pugixml.hpp>

#include "replay/pc2.h"

#include "tests/check/suite_fixture.h"

using namespace mofrag;
using namespace mofrag::test::check_suite;
namespace fs = std::filesystem;
using nlohmann::json;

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

// A binding from `mofrag bind` as the face of every case: `check init --binding` writes it into
// the suite as {"binding": …}, --update blesses the face it drives (the binding's mesh) and a
// second run passes. 3 s of the real facial take, bound to the ICT FaceKit.
TEST(CheckCli, ABindingIsTheFaceOfEveryCase) {
    if (!fs::exists(test::mofrag_binary())) GTEST_SKIP() << "mofrag binary not built";
    MOFRAG_SHARED_DATA_OR_SKIP(obj, "meshes/ict-facekit/generic_neutral_mesh.obj");
    MOFRAG_SHARED_DATA_OR_SKIP(c3d, "c3d/sample_29__Facial-Sing.c3d");
    const fs::path dir = test::temp_dir("check_binding");
    fs::create_directories(dir / "takes");
    replay::C3dReadOptions ro;
    ro.warn = [](const std::string&) {};
    Take take = replay::read_c3d(c3d, ro);
    take.frames.assign(take.frames.begin() + 1250, take.frames.begin() + 1550);
    take.first_frame += 1250;
    take.events.clear();
    take.audio.reset();
    take.analog.reset();
    replay::write_c3d(dir / "takes" / "sing.c3d", take);
    const std::string bin = test::mofrag_binary().string();
    auto r = test::run_command(bin + " bind --mesh " + obj.string() + " --markers " + (dir / "takes" / "sing.c3d").string() +
                               " --out " + (dir / "face.binding.json").string());
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const fs::path suite = dir / "ci" / "suite.json";
    // The binding is the whole face: not with a mesh.
    r = test::run_command(bin + " check init " + (dir / "takes").string() + " --out " + suite.string() + " --binding " +
                          (dir / "face.binding.json").string() + " --rig procedural");
    EXPECT_EQ(r.exit_code, 2) << r.err;
    r = test::run_command(bin + " check init " + (dir / "takes").string() + " --out " + suite.string() + " --binding " +
                          (dir / "face.binding.json").string());
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const json j = json::parse(test::read_file(suite));
    ASSERT_EQ(j["cases"].size(), 1u);
    EXPECT_EQ(fs::path(j["cases"][0]["face"]["binding"].get<std::string>()), fs::absolute(dir / "face.binding.json"));
    r = test::run_command(bin + " check " + suite.string() + " --update");
    ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
    // The golden face is the binding's mesh (the ICT FaceKit: 26719 vertices) over the take.
    const auto frames = replay::read_pc2(dir / "ci" / "goldens" / "sing.face.pc2");
    ASSERT_EQ(frames.size(), 300u);
    EXPECT_EQ(frames[0].rows(), 26719);
    r = test::run_command(bin + " check " + suite.string());
    EXPECT_EQ(r.exit_code, 0) << r.out << r.err;
}
