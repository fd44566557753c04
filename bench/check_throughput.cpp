// Throughput of `mofrag check --speed max`: one case of a 3,000-frame, 73-marker session (the
// ICT FaceKit rig's markers moved by its ARKit shapes with head motion) through the loopback
// feed, the cleaning chain and the ICT FaceKit face. Prints JSON: frames, seconds, frames per
// second and the multiple of real time.
//   bench_check_throughput [--frames 3000] [--rate 100]
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <nlohmann/json.hpp>

#include "bench/deform_ict.h"
#include "check/run.h"
#include "live/faces.h"
#include "replay/c3d.h"
#include "sim/face_rig.h"
#include "tests/live/fixture.h"

namespace fs = std::filesystem;
using namespace mofrag;

int main(int argc, char** argv) {
    int frames = 3000;
    double rate = 100;
    for (int i = 1; i + 1 < argc; i += 2) {
        if (!std::strcmp(argv[i], "--frames")) frames = std::atoi(argv[i + 1]);
        else if (!std::strcmp(argv[i], "--rate")) rate = std::atof(argv[i + 1]);
    }
    const fs::path ict = bench::ict_dir();
    if (!fs::exists(ict)) {
        std::fprintf(stderr, "bench_check_throughput: %s not found (set MOFRAG_SHARED_DATA)\n", ict.c_str());
        return 1;
    }
    try {
        const sim::FaceRig rig = sim::load_rig(ict);
        const test::RigTake rt = test::rig_take(rig, frames, rate);
        const fs::path dir = fs::temp_directory_path() / ("mofrag_bench_check_" + std::to_string(::getpid()));
        fs::create_directories(dir);
        replay::write_c3d(dir / "session.c3d", rt.take);
        check::Case c;
        c.name = "ict";
        c.source = dir / "session.c3d";
        c.face.rig = ict.string();
        c.engine.deform.threads = 1;
        const auto t0 = std::chrono::steady_clock::now();
        const auto face = live::load_face(c.face.rig, std::nullopt, std::nullopt);
        const double setup_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        const check::CaseOutputs out = check::run_case(c, check::Speed::Max, dir / "out");
        const double real_s = frames / rate;
        nlohmann::json j{{"frames", out.report.frames},
                         {"markers", rt.take.marker_count()},
                         {"vertices", face && face->mesh ? face->mesh->V.rows() : 0},
                         {"rate_hz", rate},
                         {"face_frames", out.report.face_frames},
                         {"case_seconds", out.seconds},
                         {"face_load_seconds", setup_s},
                         {"setup_seconds", out.setup_seconds},
                         {"stream_seconds", out.stream_seconds},
                         {"realtime_factor_streaming", real_s / std::max(1e-9, out.stream_seconds)},
                         {"pipeline_p50_ms", out.report.pipeline.p50_ms},
                         {"pipeline_p99_ms", out.report.pipeline.p99_ms},
                         {"frames_per_second", out.report.frames / out.seconds},
                         {"realtime_factor", real_s / out.seconds},
                         {"face_p50_ms", out.report.face.p50_ms},
                         {"process_p99_ms", out.process_p99_ms}};
        std::cout << j.dump(2) << '\n';
        fs::remove_all(dir);
    } catch (const std::exception& e) {
        std::fprintf(stderr, "bench_check_throughput: %s\n", e.what());
        return 1;
    }
    return 0;
}
