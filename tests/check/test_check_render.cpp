// `mofrag check --render-failures` with no display: a failing face beside its golden, to MP4
// through EGL's surfaceless platform. Slow (renders a video).
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "replay/c3d.h"
#include "tests/support/test_support.h"
#include "tests/live/fixture.h"

namespace fs = std::filesystem;
using nlohmann::json;
using namespace mofrag;

TEST(CheckRender, AFailingFaceIsRenderedBesideItsGoldenWithoutADisplay) {
    const fs::path dir = test::temp_dir("check_render");
    replay::write_c3d(dir / "take.c3d", test::rig_take(test::rig(), 60, 60).take);
    json suite = {{"version", 1},
                  {"cases",
                   {{{"name", "face"},
                     {"source", "take.c3d"},
                     {"face", "procedural"},
                     {"tolerances", {{"mesh_max_mm", 0.01}}}}}}};
    test::write_file(dir / "suite.json", suite.dump());
    const std::string bin = "env -u DISPLAY -u WAYLAND_DISPLAY " + test::mofrag_binary().string();
    auto r = test::run_command(bin + " check " + (dir / "suite.json").string() + " --update");
    ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
    suite["cases"][0]["method"] = "linear";  // a different deformer: the face changes
    test::write_file(dir / "suite.json", suite.dump());
    r = test::run_command(bin + " check " + (dir / "suite.json").string() + " --render-failures " +
                          (dir / "videos").string() + " --json " + (dir / "v.json").string());
    EXPECT_EQ(r.exit_code, 1) << r.out << r.err;
    const json v = json::parse(test::read_file(dir / "v.json"));
    ASSERT_EQ(v["cases"].size(), 1u);
    EXPECT_EQ(v["cases"][0]["verdict"], "fail");
    const std::string video = v["cases"][0].value("video", "");
    EXPECT_NE(video.find("left: output, right: golden"), std::string::npos) << video << "\n" << r.out << r.err;
    ASSERT_TRUE(fs::exists(dir / "videos" / "face.mp4")) << r.out << r.err;
    EXPECT_GT(fs::file_size(dir / "videos" / "face.mp4"), 1000u);
}
