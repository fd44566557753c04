// Measurement, not an assertion: UI frame rate of the monitor on a 120 Hz loopback feed
// driving the 26k-vertex ICT FaceKit neutral mesh, as drawn by this machine's GL (Mesa
// llvmpipe under Xvfb). The figure is printed and recorded as a test property.
#include <gtest/gtest.h>

#include <cmath>
#include <iostream>
#include <nlohmann/json.hpp>

#include "capture/vicon_server.h"
#include "display.h"
#include "sim/face_rig.h"
#include "tests/support/test_support.h"

using namespace mofrag;

TEST(ViewFps, IctFaceKitAt120Hz) {
    MOFRAG_DISPLAY_OR_SKIP();
    MOFRAG_SHARED_DATA_OR_SKIP(neutral, "meshes/ict-facekit/generic_neutral_mesh.obj");
    const auto dir = neutral.parent_path();
    const sim::FaceRig rig = sim::load_rig(dir);
    Take t;
    t.layout = rig.layout;
    t.rate_hz = 120;
    for (int k = 0; k < 480; ++k) {
        double time = k / 120.0;
        Positions P = sim::marker_positions(rig, sim::ArkitWeights{{"jawOpen", 0.5 + 0.5 * std::sin(4 * time)}});
        MarkerFrame f(t.layout.size());
        f.index = k + 1;
        f.source_time_s = time;
        for (int i = 0; i < P.rows(); ++i) f.set(i, P.row(i).transpose());
        t.frames.push_back(std::move(f));
    }
    capture::ServerOptions so;
    so.port = 0;
    so.loop = true;
    so.log = [](const std::string&) {};
    capture::ViconServer server(capture::take_script(t, "face"), so);
    server.start();
    auto r = test::run_command(test::mofrag_binary().string() + " view --feed 127.0.0.1:" +
                               std::to_string(server.port()) + " --rig " + dir.string() +
                               " --exit-after-frames 300 --json");
    server.stop();
    ASSERT_EQ(r.exit_code, 0) << r.err;
    auto j = nlohmann::json::parse(r.out);
    std::cout << "[ measured ] UI " << j["ui_fps"] << " fps, states " << j["state_fps"] << " /s, feed frames "
              << j["frames_processed"] << ", latency " << j["latency_mean_ms"] << " ms mean, p50 " << j["latency_p50_ms"] << ", p99 " << j["latency_p99_ms"] << ", " << j["gl_renderer"]
              << ", " << rig.neutral.vertex_count() << " vertices; ms per UI frame " << j["ms_per_frame"]
              << ", build " << j["build_ms"] << " ms per state\n";
    RecordProperty("ui_fps", std::to_string(j["ui_fps"].get<double>()));
    EXPECT_GT(j["ui_frames"].get<int>(), 0);
}
