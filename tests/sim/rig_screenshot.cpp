// sim_rig_screenshot: renders a pose of a face rig with the viewer's off-screen OpenGL
// renderer (needs a display; Xvfb is fine):
//   xvfb-run -a sim_rig_screenshot OUT.png [--rig procedural|DIR] [--yaw DEG] [--pitch DEG]
//                                  [--markers] [SHAPE=WEIGHT ...]
#include <cstdio>
#include <memory>
#include <string>

#include "sim/face_rig.h"
#include "viewer/offscreen.h"

using namespace mofrag;

int main(int argc, char** argv) {
    if (argc < 2) {
        std::fprintf(stderr, "usage: sim_rig_screenshot OUT.png [--rig R] [--yaw D] [--pitch D] [--markers] [SHAPE=W ...]\n");
        return 2;
    }
    try {
        std::string out = argv[1], rig_spec = "procedural";
        float yaw = 0, pitch = 0;
        bool markers = false;
        sim::ArkitWeights w;
        for (int i = 2; i < argc; ++i) {
            std::string a = argv[i];
            if (a == "--rig" && i + 1 < argc) rig_spec = argv[++i];
            else if (a == "--yaw" && i + 1 < argc) yaw = std::stof(argv[++i]);
            else if (a == "--pitch" && i + 1 < argc) pitch = std::stof(argv[++i]);
            else if (a == "--markers") markers = true;
            else if (auto eq = a.find('='); eq != std::string::npos) w[a.substr(0, eq)] = std::stod(a.substr(eq + 1));
            else throw std::runtime_error("unknown argument " + a);
        }
        const sim::FaceRig rig = sim::rig_from_spec(rig_spec);
        viewer::ViewState s;
        s.mesh = std::make_shared<const Mesh>(rig.neutral);
        s.V = std::make_shared<const Eigen::MatrixX3f>(sim::posed_vertices(rig, w).cast<float>());
        if (markers) {
            s.layout = std::make_shared<const MarkerLayout>(rig.layout);
            s.markers = sim::marker_positions(rig, w);
            s.state.assign(static_cast<size_t>(rig.layout.size()), SampleState::Measured);
        }
        viewer::Camera cam = viewer::Camera::framing(s);
        cam.yaw_deg = yaw;
        cam.pitch_deg = pitch;
        viewer::RenderOptions ro;
        ro.markers = markers;
        ro.triangulation = false;
        ro.head_axes = false;
        viewer::OffscreenRenderer r(720, 860);
        viewer::write_png(out, r.render(s, cam, ro));
        std::printf("%s (%s)\n", out.c_str(), r.gl_renderer().c_str());
        return 0;
    } catch (const std::exception& e) {
        std::fprintf(stderr, "sim_rig_screenshot: %s\n", e.what());
        return 1;
    }
}
