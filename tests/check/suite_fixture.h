#pragma once
// The suite of the check tests: generated takes of the procedural rig (known expressions and
// head motion, tests/live/fixture.h), a session log recorded from one of them, the rig as an
// OBJ and a layout, and short copies of the real facial capture sample_29__Facial-Sing.c3d;
// written once per test executable, and blessed once (--update) on first use.
#include <gtest/gtest.h>

#include <chrono>
#include <fstream>
#include <functional>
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

namespace mofrag::test::check_suite {

using namespace mofrag;

namespace fs = std::filesystem;
using nlohmann::json;

// A raw session log of `take` as `record --raw` writes it: the take served on a loopback feed,
// every packet the client received appended with its receive time.
inline void record_session_log(const Take& take, const fs::path& out) {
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

inline Take trimmed(Take t, std::int64_t frames) {
    if (t.frame_count() > frames) t.frames.resize(static_cast<size_t>(frames));
    t.audio.reset();
    t.analog.reset();
    t.events.clear();
    return t;
}

// The suite and its inputs, written once for every test of this file.
inline const Data& data() {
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

inline check::SuiteReport run(const fs::path& suite, bool update = false, int jobs = 2) {
    check::CheckOptions o;
    o.jobs = jobs;
    o.update = update;
    return check::run_suite(check::read_suite(suite), o);
}

inline std::map<std::string, const check::CaseResult*> by_name(const check::SuiteReport& r) {
    std::map<std::string, const check::CaseResult*> m;
    for (const auto& c : r.cases) m[c.name] = &c;
    return m;
}

inline std::set<std::string> failing(const check::SuiteReport& r) {
    std::set<std::string> s;
    for (const auto& c : r.cases)
        if (c.failed()) s.insert(c.name);
    return s;
}

inline std::string lines(const check::CaseResult& c) {
    std::string s = c.error;
    for (const auto& f : c.failures) s += "\n  " + f;
    return s;
}

// A copy of the blessed suite with `edit` applied, beside it (same goldens, same inputs).
inline fs::path edited_suite(const std::string& tag, const std::function<void(json&)>& edit) {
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

inline json& case_json(json& suite, const std::string& name) {
    for (auto& c : suite["cases"])
        if (c["name"] == name) return c;
    throw std::runtime_error("no case " + name);
}

// The suite blessed once, then checked by a second, separate run.
inline const check::SuiteReport& blessed() {
    static const check::SuiteReport r = [] {
        const check::SuiteReport up = run(data().suite, true);
        for (const auto& c : up.cases) EXPECT_EQ(c.verdict, "updated") << c.name << ": " << lines(c);
        return run(data().suite);
    }();
    return r;
}

}  // namespace mofrag::test::check_suite
