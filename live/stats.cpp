#include "live/stats.h"

#include <algorithm>
#include <cmath>

namespace mofrag::live {

LatencyHistogram::LatencyHistogram() : bins_(static_cast<size_t>(kBins), 0) {}

void LatencyHistogram::add(double seconds) noexcept {
    if (!std::isfinite(seconds)) return;
    seconds = std::max(0.0, seconds);
    const double us = seconds * 1e6;
    if (us < kBins) ++bins_[static_cast<size_t>(us)];
    else ++overflow_;
    ++count_;
    sum_s_ += seconds;
    max_s_ = std::max(max_s_, seconds);
}

void LatencyHistogram::clear() noexcept {
    std::fill(bins_.begin(), bins_.end(), 0);
    count_ = overflow_ = 0;
    sum_s_ = max_s_ = 0;
}

double LatencyHistogram::quantile_ms(double q) const noexcept {
    if (count_ == 0) return 0;
    q = std::clamp(q, 0.0, 1.0);
    // The sample of rank ceil(q·n) (1-based), reported at its bin's centre.
    const auto rank = std::max<std::int64_t>(1, static_cast<std::int64_t>(std::ceil(q * static_cast<double>(count_))));
    std::int64_t seen = 0;
    for (int b = 0; b < kBins; ++b) {
        seen += bins_[static_cast<size_t>(b)];
        if (seen >= rank) return std::min(max_ms(), 1e-3 * (b + 0.5));
    }
    return max_ms();
}

LatencySummary summarize(const LatencyHistogram& h) {
    return {h.count(), h.quantile_ms(0.5), h.quantile_ms(0.99), h.mean_ms(), h.max_ms()};
}

void StatsSink::begin(const Engine& engine) {
    names_ = engine.layout().names();
    occluded_.assign(names_.size(), 0);
    engine_ = &engine;
    reset();
    r_.nominal_rate_hz = engine.rate_hz();
}

void StatsSink::reset() noexcept {
    std::fill(occluded_.begin(), occluded_.end(), 0);
    const double nominal = r_.nominal_rate_hz;
    r_ = {};
    r_.nominal_rate_hz = nominal;
    queue_.clear();
    pipeline_.clear();
    face_.clear();
    total_.clear();
    has_last_ = false;
}

void StatsSink::frame(const EngineFrame& f) noexcept {
    const clean::PipelineFrame& p = *f.pipeline;
    const MarkerFrame& raw = p.raw;
    if (has_last_) {
        if (raw.index > last_index_ + 1) r_.dropped += raw.index - last_index_ - 1;
        else if (raw.index <= last_index_) ++r_.out_of_order;
    } else {
        first_t_ = raw.source_time_s;
    }
    last_index_ = std::max(has_last_ ? last_index_ : raw.index, raw.index);
    has_last_ = true;
    last_t_ = raw.source_time_s;
    ++r_.frames;
    if (f.face_updated) ++r_.face_frames;
    const int n = std::min(raw.size(), static_cast<int>(occluded_.size()));
    for (int i = 0; i < n; ++i)
        if (!raw.valid(i)) ++occluded_[static_cast<size_t>(i)];
    r_.measured += p.counts.measured;
    r_.predicted += p.counts.predicted;
    r_.rejected += p.counts.rejected;
    r_.occluded += p.counts.occluded;
    switch (p.pose_status) {
        case clean::PoseStatus::Jig: ++r_.pose_jig; break;
        case clean::PoseStatus::Degraded: ++r_.pose_degraded; break;
        case clean::PoseStatus::Held: ++r_.pose_held; break;
        case clean::PoseStatus::None: ++r_.pose_none; break;
    }
    if (raw.receive_time_s >= latency_from_s_) {
        queue_.add(f.times.queue_s);
        pipeline_.add(f.times.pipeline_s);
        if (f.face_updated) face_.add(f.times.face_s);
        total_.add(f.times.total_s);
    }
}

RunReport StatsSink::report() const {
    RunReport r = r_;
    const double span = last_t_ - first_t_;
    r.source_rate_hz = r.frames > 1 && span > 0 ? static_cast<double>(r.frames - 1) / span : 0;
    r.markers = names_;
    r.resized_frames = engine_ ? engine_->resized_frames() : 0;
    r.occluded_pct.resize(occluded_.size());
    for (size_t i = 0; i < occluded_.size(); ++i)
        r.occluded_pct[i] = r.frames > 0 ? 100.0 * static_cast<double>(occluded_[i]) / static_cast<double>(r.frames) : 0;
    r.queue = summarize(queue_);
    r.pipeline = summarize(pipeline_);
    r.face = summarize(face_);
    r.total = summarize(total_);
    return r;
}

nlohmann::json to_json(const LatencySummary& s) {
    return {{"count", s.count}, {"p50_ms", s.p50_ms}, {"p99_ms", s.p99_ms}, {"mean_ms", s.mean_ms}, {"max_ms", s.max_ms}};
}

nlohmann::json to_json(const RunReport& r, bool per_marker) {
    nlohmann::json j{{"frames", r.frames},
                     {"dropped", r.dropped},
                     {"out_of_order", r.out_of_order},
                     {"face_frames", r.face_frames},
                     {"resized_frames", r.resized_frames},
                     {"source_rate_hz", r.source_rate_hz},
                     {"nominal_rate_hz", r.nominal_rate_hz},
                     {"samples", {{"measured", r.measured}, {"predicted", r.predicted}, {"rejected", r.rejected},
                                  {"occluded", r.occluded}}},
                     {"pose", {{"jig", r.pose_jig}, {"degraded", r.pose_degraded}, {"held", r.pose_held},
                               {"none", r.pose_none}}},
                     {"latency_ms", {{"queue", to_json(r.queue)}, {"pipeline", to_json(r.pipeline)},
                                     {"face", to_json(r.face)}, {"total", to_json(r.total)}}}};
    if (per_marker) {
        nlohmann::json m = nlohmann::json::object();
        for (size_t i = 0; i < r.markers.size() && i < r.occluded_pct.size(); ++i) m[r.markers[i]] = r.occluded_pct[i];
        j["occluded_pct"] = m;
    }
    return j;
}

}  // namespace mofrag::live
