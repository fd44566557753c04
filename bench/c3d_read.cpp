// Reading a large float C3D: 100k frames x 73 markers, generated once with the streaming
// writer (so the set-up itself stays small in memory). Reports read time per iteration and,
// as counters, the file size, the in-memory size of the Take and the process peak RSS.
#include <benchmark/benchmark.h>
#include <sys/resource.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>

#include "replay/c3d.h"

using namespace mofrag;

namespace {

constexpr int kMarkers = 73;
constexpr int kFrames = 100000;

const std::filesystem::path& big_file() {
    static const std::filesystem::path path = [] {
        const auto p = std::filesystem::temp_directory_path() / (std::string("mofrag-bench-c3d-") + std::to_string(getpid()) + ".c3d");
        std::vector<std::string> names;
        for (int i = 0; i < kMarkers; ++i) {
            std::string name = "M";
            name += std::to_string(i);
            names.push_back(name);
        }
        const MarkerLayout layout = MarkerLayout::from_names(names);
        replay::C3dStreamWriter w;
        w.open(p, layout, 120.0);
        MarkerFrame f(kMarkers);
        for (int t = 0; t < kFrames; ++t) {
            for (int i = 0; i < kMarkers; ++i) {
                if ((t + 13 * i) % 97 == 0) {
                    f.state[static_cast<size_t>(i)] = SampleState::Occluded;
                    continue;
                }
                f.set(i, Eigen::Vector3d(100 * std::sin(0.01 * t + i), 50.0 * i, 1000 + std::cos(0.02 * t)));
                f.residual[i] = 0.3f;
            }
            w.append(f);
        }
        w.close();
        std::atexit([] { std::filesystem::remove(big_file()); });
        return p;
    }();
    return path;
}

double peak_rss_mb() {
    rusage u{};
    getrusage(RUSAGE_SELF, &u);
    return static_cast<double>(u.ru_maxrss) / 1024.0;  // ru_maxrss is KiB on Linux
}

void BM_C3dRead100kFrames73Markers(benchmark::State& state) {
    const auto& path = big_file();
    const double rss_before = peak_rss_mb();
    replay::C3dReadOptions o;
    o.warn = [](const std::string&) {};
    std::int64_t frames = 0;
    for (auto _ : state) {
        Take t = replay::read_c3d(path, o);
        frames = t.frame_count();
        benchmark::DoNotOptimize(t.frames.back().P(0, 0));
    }
    const double file_mb = static_cast<double>(std::filesystem::file_size(path)) / (1024.0 * 1024.0);
    // Per frame the Take holds #markers x 3 doubles, a state byte and a float residual per marker.
    const double take_mb =
        static_cast<double>(frames) * (kMarkers * (3 * 8 + 1 + 4) + sizeof(MarkerFrame)) / (1024.0 * 1024.0);
    state.counters["frames"] = static_cast<double>(frames);
    state.counters["file_MB"] = file_mb;
    state.counters["take_MB"] = take_mb;
    state.counters["peak_rss_before_MB"] = rss_before;
    state.counters["peak_rss_MB"] = peak_rss_mb();
    state.counters["peak_rss_over_file"] = peak_rss_mb() / file_mb;
}
BENCHMARK(BM_C3dRead100kFrames73Markers)->Unit(benchmark::kMillisecond)->Iterations(3);

}  // namespace

BENCHMARK_MAIN();
