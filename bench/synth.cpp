// Speed of visual-speech synthesis: one sentence (selection + warp + RBF + blend, Festival
// excluded), and the unit index of a generated 10,000-sentence corpus (build, query).
#include <benchmark/benchmark.h>

#include <random>

#include "synth/select.h"
#include "synth/synthesize.h"
#include "synth/synthetic_corpus.h"

using namespace mofrag;
using namespace mofrag::synth;

namespace {

// 73 markers at 120 Hz like the built-in actor; 60 sentences covering the grammar's diphones.
const UnitDatabase& corpus_db() {
    static const UnitDatabase db = [] {
        SyntheticCorpusOptions o;
        o.sentences = 60;
        o.markers = 73;
        return UnitDatabase::build(synthetic_layout(o.markers), o.rate_hz, synthetic_corpus(o));
    }();
    return db;
}

tts::Utterance target_sentence() {
    SyntheticCorpusOptions o;
    o.markers = 73;
    const auto t = synthetic_take("t", "the time is now a little after twenty to eleven in the afternoon", o, 77);
    tts::Utterance u;
    u.phones = t.phones;
    u.words = t.words;
    u.audio.samples.assign(static_cast<size_t>(t.phones.back().end_s * 16000), 0.f);
    return u;
}

void BM_SynthesizeSentence(benchmark::State& state) {
    const auto& db = corpus_db();
    const auto u = target_sentence();
    SynthOptions o;
    o.select = state.range(0) ? SelectMethod::Viterbi : SelectMethod::Greedy;
    for (auto _ : state) {
        auto r = synthesize(db, u, o);
        benchmark::DoNotOptimize(r.take.frames.data());
    }
    state.SetLabel(state.range(0) ? "viterbi" : "greedy");
}
BENCHMARK(BM_SynthesizeSentence)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

std::vector<CorpusTake> big_corpus() {
    SyntheticCorpusOptions o;
    o.sentences = 10000;
    o.markers = 1;  // the index only sees phones; keep memory small
    o.cover_diphones = false;
    return synthetic_corpus(o);
}

void BM_BuildIndex10k(benchmark::State& state) {
    const auto takes = big_corpus();
    for (auto _ : state) {
        auto db = UnitDatabase::build(synthetic_layout(1), 120, takes);
        benchmark::DoNotOptimize(db.index().sa().data());
    }
    state.counters["phones"] = static_cast<double>(UnitDatabase::build(synthetic_layout(1), 120, takes).index().size());
}
BENCHMARK(BM_BuildIndex10k)->Unit(benchmark::kMillisecond)->Iterations(3);

void BM_LongestMatchQuery10k(benchmark::State& state) {
    static const UnitDatabase db = UnitDatabase::build(synthetic_layout(1), 120, big_corpus());
    // Queries: phone sequences of new grammar sentences, from every start position.
    SyntheticCorpusOptions o;
    o.markers = 1;
    const auto all = grammar_sentences();
    std::vector<std::vector<std::int32_t>> queries;
    for (int i = 0; i < 50; ++i) {
        const auto t = synthetic_take("q", all[static_cast<size_t>(i * 41) % all.size()], o, 9000 + static_cast<unsigned>(i));
        queries.push_back(target_ids(db, t.phones));
    }
    size_t q = 0, start = 0;
    for (auto _ : state) {
        const auto& ids = queries[q];
        auto r = db.prefix_ranges(std::span<const std::int32_t>(ids.data() + start, ids.size() - start));
        benchmark::DoNotOptimize(r.data());
        if (++start + 1 >= ids.size()) {
            start = 0;
            q = (q + 1) % queries.size();
        }
    }
}
BENCHMARK(BM_LongestMatchQuery10k)->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
