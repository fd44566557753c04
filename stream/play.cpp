#include "stream/play.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <thread>

#include "core/error.h"

namespace mofrag::stream {

namespace {
constexpr int kBinsPerMs = 1000;
constexpr int kBins = 50 * kBinsPerMs + 1;
}  // namespace

bool PlayOptions::valid(std::string*) const { return true; }

LatencyHistogram::LatencyHistogram() : bins_(kBins, 0) {}

void LatencyHistogram::add(double seconds) noexcept {
    const double us = std::max(0.0, seconds * 1e6);
    const auto bin = static_cast<std::size_t>(std::min<double>(kBins - 1, std::floor(us)));
    ++bins_[bin];
    ++count_;
    max_s_ = std::max(max_s_, seconds);
}

LatencySummary LatencyHistogram::summary() const {
    LatencySummary s;
    s.frames = count_;
    s.max_ms = max_s_ * 1e3;
    if (count_ == 0) return s;
    auto quantile = [&](double q) {
        const auto rank = static_cast<std::int64_t>(std::ceil(q * static_cast<double>(count_)));
        std::int64_t seen = 0;
        for (std::size_t b = 0; b < bins_.size(); ++b) {
            seen += bins_[b];
            if (seen >= std::max<std::int64_t>(rank, 1)) return (static_cast<double>(b) + 1) / kBinsPerMs;  // bin's upper edge
        }
        return s.max_ms;
    };
    s.p50_ms = quantile(0.50);
    s.p99_ms = quantile(0.99);
    return s;
}

PlaySummary play_weights(const std::vector<FaceWeights>& frames, const PlayOptions& options,
                         std::span<FaceOutput* const> outputs, const std::function<bool()>& stop) {
    std::string why;
    if (!options.valid(&why)) throw UsageError(why);
    if (frames.empty()) throw UsageError("the take has no frames to play");
    using clock = std::chrono::steady_clock;
    const double t_first = frames.front().time_s;
    const double span_s = frames.back().time_s - t_first;
    const double step_s = frames.size() > 1 ? span_s / static_cast<double>(frames.size() - 1) : 1.0 / 60;
    const double pass_s = span_s + step_s;

    PlaySummary summary;
    LatencyHistogram histogram;
    FaceWeights w;
    const auto start = clock::now();
    for (int pass = 0;; ++pass) {
        summary.passes = pass + 1;
        for (const FaceWeights& f : frames) {
            if (stop && stop()) {
                summary.stopped = true;
                break;
            }
            const double due_s = pass * pass_s + (f.time_s - t_first);
            const auto due = start + std::chrono::duration_cast<clock::duration>(std::chrono::duration<double>(due_s));
            std::this_thread::sleep_until(due);
            w = f;
            w.time_s = f.time_s + pass * pass_s;
            const auto t0 = clock::now();
            for (FaceOutput* out : outputs) out->send(w);
            const auto t1 = clock::now();
            histogram.add(std::chrono::duration<double>(t1 - t0).count());
            summary.late_ms_max = std::max(summary.late_ms_max, std::chrono::duration<double, std::milli>(t0 - due).count());
            ++summary.frames;
            summary.elapsed_s = std::chrono::duration<double>(t1 - start).count();
        }
        if (summary.stopped || !options.loop) break;
    }
    summary.latency = histogram.summary();
    return summary;
}

}  // namespace mofrag::stream
