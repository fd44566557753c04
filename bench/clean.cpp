// Throughput of the online cleaning chain (filter + gate + gap prediction + rigid removal)
// on 73 markers of generated facial data at 100 Hz, one core.
#include <benchmark/benchmark.h>

#include "clean/kalman_filter.h"
#include "clean/pipeline.h"
#include "tests/clean/ground_truth.h"

using namespace mofrag;
using namespace mofrag::clean;

namespace {

const test::GroundTruth& data() {
    static const test::GroundTruth g = [] {
        test::GroundTruthOptions o;
        o.face_markers = 63;
        o.stable_markers = 4;
        o.jig_markers = 6;  // 73 markers
        o.frames = 2000;
        return test::make_ground_truth(o);
    }();
    return g;
}

void run_chain(benchmark::State& state, PipelineOptions po) {
    const auto& g = data();
    Pipeline p(g.measured.layout, po);
    size_t t = 0;
    for (auto _ : state) {
        const PipelineFrame& f = p.process(g.measured.frames[t]);
        benchmark::DoNotOptimize(f.stabilized.P.data());
        if (++t == g.measured.frames.size()) t = 0;
    }
    state.SetItemsProcessed(state.iterations());
    state.counters["markers"] = g.measured.marker_count();
}

void BM_OnlineChain_CV(benchmark::State& s) { run_chain(s, PipelineOptions{}); }
void BM_OnlineChain_CA(benchmark::State& s) {
    PipelineOptions po;
    po.kalman.model = MotionModel::ConstantAcceleration;
    po.kalman.process_noise = 4e5;
    run_chain(s, po);
}
void BM_OnlineChain_CV_FixedLag8(benchmark::State& s) {
    PipelineOptions po;
    po.kalman.fixed_lag_frames = 8;
    run_chain(s, po);
}
void BM_FilterOnly(benchmark::State& s) {
    PipelineOptions po;
    po.stabilize = false;
    run_chain(s, po);
}
void BM_RigidOnly(benchmark::State& s) {
    PipelineOptions po;
    po.filter = false;
    run_chain(s, po);
}

}  // namespace

BENCHMARK(BM_OnlineChain_CV)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_OnlineChain_CA)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_OnlineChain_CV_FixedLag8)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_FilterOnly)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_RigidOnly)->Unit(benchmark::kMicrosecond);
BENCHMARK_MAIN();
