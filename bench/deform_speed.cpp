// Speed of per-frame reconstruction (BIDs vs the rbf and linear baselines vs a plain memcpy of
// the same output bytes) on the ICT FaceKit mesh and on its 4× subdivision, and the set-up
// (triangulation + projection) time. Google Benchmark; --benchmark_format=json for JSON.
#include <benchmark/benchmark.h>

#include <cstring>
#include <map>
#include <memory>

#include "bench/deform_ict.h"
#include "deform/deformer.h"

using namespace mofrag;

namespace {

// One midpoint subdivision: every triangle → 4 (new vertices at edge midpoints).
Mesh subdivide(const Mesh& m) {
    Mesh out;
    std::map<std::pair<int, int>, int> mid;
    std::vector<Eigen::Vector3d> V;
    for (Eigen::Index i = 0; i < m.V.rows(); ++i) V.push_back(m.V.row(i).transpose());
    auto midpoint = [&](int a, int b) {
        if (a > b) std::swap(a, b);
        auto it = mid.find({a, b});
        if (it != mid.end()) return it->second;
        V.push_back(0.5 * (V[static_cast<size_t>(a)] + V[static_cast<size_t>(b)]));
        const int id = static_cast<int>(V.size()) - 1;
        mid[{a, b}] = id;
        return id;
    };
    std::vector<Eigen::Vector3i> F;
    for (Eigen::Index f = 0; f < m.F.rows(); ++f) {
        const int a = m.F(f, 0), b = m.F(f, 1), c = m.F(f, 2);
        const int ab = midpoint(a, b), bc = midpoint(b, c), ca = midpoint(c, a);
        F.emplace_back(a, ab, ca);
        F.emplace_back(ab, b, bc);
        F.emplace_back(ca, bc, c);
        F.emplace_back(ab, bc, ca);
    }
    out.V.resize(static_cast<Eigen::Index>(V.size()), 3);
    for (size_t i = 0; i < V.size(); ++i) out.V.row(static_cast<Eigen::Index>(i)) = V[i].transpose();
    out.F.resize(static_cast<Eigen::Index>(F.size()), 3);
    for (size_t i = 0; i < F.size(); ++i) out.F.row(static_cast<Eigen::Index>(i)) = F[i].transpose();
    return out;
}

struct Fixture {
    bench::IctFace face;
    Mesh sub;
    std::vector<Positions> frames;  // two expressions, alternated
    static Fixture& get() {
        static Fixture f = [] {
            Fixture x;
            x.face = bench::ict_face();
            x.sub = subdivide(x.face.mesh);
            const Eigen::MatrixX3d jaw = bench::read_ict("jawOpen").V, smile = bench::read_ict("mouthSmile_L").V;
            for (const Eigen::MatrixX3d* s : {&jaw, &smile}) {
                Positions P(x.face.layout.size(), 3);
                for (int i = 0; i < x.face.layout.size(); ++i) {
                    const int v = *x.face.layout[i].vertex;
                    P.row(i) = x.face.mesh.V.row(v) + 0.6 * (s->row(v) - x.face.mesh.V.row(v));
                }
                x.frames.push_back(P);
            }
            return x;
        }();
        return f;
    }
    const Mesh& mesh(int which) const { return which == 0 ? face.mesh : sub; }
};

std::map<std::tuple<int, int, int>, std::unique_ptr<deform::Deformer>>& cache() {
    static std::map<std::tuple<int, int, int>, std::unique_ptr<deform::Deformer>> c;
    return c;
}

deform::Deformer& deformer(deform::Method m, int which, int threads) {
    auto& c = cache();
    const auto key = std::make_tuple(static_cast<int>(m), which, threads);
    auto it = c.find(key);
    if (it == c.end()) {
        const Fixture& f = Fixture::get();
        deform::DeformOptions o;
        o.threads = threads;
        it = c.emplace(key, deform::make_deformer(m, f.mesh(which), f.face.layout, f.face.rest, o)).first;
    }
    return *it->second;
}

// state.range(0): 0 = ICT mesh, 1 = 4× subdivided; range(1): threads (0 = all)
void BM_Reconstruct(benchmark::State& state, deform::Method m) {
    const Fixture& f = Fixture::get();
    const int which = static_cast<int>(state.range(0));
    deform::Deformer& d = deformer(m, which, static_cast<int>(state.range(1)));
    Eigen::MatrixX3d V(f.mesh(which).V.rows(), 3);
    const std::vector<SampleState> valid(static_cast<size_t>(f.face.layout.size()), SampleState::Measured);
    size_t k = 0;
    for (auto _ : state) {
        d.deform(f.frames[k++ & 1], valid, V);
        benchmark::DoNotOptimize(V.data());
        benchmark::ClobberMemory();
    }
    state.SetItemsProcessed(static_cast<int64_t>(state.iterations()) * V.rows());
    state.counters["vertices"] = static_cast<double>(V.rows());
}

void BM_Memcpy(benchmark::State& state) {
    const Fixture& f = Fixture::get();
    const Eigen::MatrixX3d& src = f.mesh(static_cast<int>(state.range(0))).V;
    Eigen::MatrixX3d dst(src.rows(), 3);
    for (auto _ : state) {
        std::memcpy(dst.data(), src.data(), sizeof(double) * static_cast<size_t>(src.size()));
        benchmark::DoNotOptimize(dst.data());
        benchmark::ClobberMemory();
    }
    state.SetItemsProcessed(static_cast<int64_t>(state.iterations()) * src.rows());
    state.SetBytesProcessed(static_cast<int64_t>(state.iterations()) * static_cast<int64_t>(sizeof(double) * src.size()));
}

void BM_Setup(benchmark::State& state, deform::Method m) {
    const Fixture& f = Fixture::get();
    const Mesh& mesh = f.mesh(static_cast<int>(state.range(0)));
    for (auto _ : state) {
        auto d = deform::make_deformer(m, mesh, f.face.layout, f.face.rest);
        benchmark::DoNotOptimize(d.get());
    }
    state.counters["vertices"] = static_cast<double>(mesh.V.rows());
}

}  // namespace

BENCHMARK_CAPTURE(BM_Reconstruct, bids, deform::Method::Bids)->ArgsProduct({{0, 1}, {0, 1}})->Unit(benchmark::kMicrosecond)->UseRealTime();
BENCHMARK_CAPTURE(BM_Reconstruct, rbf, deform::Method::Rbf)->ArgsProduct({{0, 1}, {0, 1}})->Unit(benchmark::kMicrosecond)->UseRealTime();
BENCHMARK_CAPTURE(BM_Reconstruct, linear, deform::Method::Linear)->ArgsProduct({{0, 1}, {0}})->Unit(benchmark::kMicrosecond)->UseRealTime();
BENCHMARK(BM_Memcpy)->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond)->UseRealTime();
BENCHMARK_CAPTURE(BM_Setup, bids, deform::Method::Bids)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond)->Iterations(3)->UseRealTime();
BENCHMARK_CAPTURE(BM_Setup, rbf, deform::Method::Rbf)->Arg(0)->Unit(benchmark::kMillisecond)->Iterations(3)->UseRealTime();

BENCHMARK_MAIN();
