#include "capture/feed_monitor.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>

namespace mofrag::capture {

namespace {

double percentile(std::vector<double> v, double q) {
    if (v.empty()) return 0;
    const auto k = static_cast<std::size_t>(std::clamp(q, 0.0, 1.0) * static_cast<double>(v.size() - 1));
    std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
    return v[k];
}

}  // namespace

void FeedMonitor::add(const MarkerFrame& f, const MarkerLayout& layout) {
    if (static_cast<int>(names_.size()) < layout.size()) {
        names_ = layout.names();
        occluded_.resize(names_.size(), frames_);  // markers new to the layout were absent so far
    }
    if (frames_ == 0) {
        first_index_ = f.index;
        first_t_ = f.receive_time_s;
        if (f.timecode) first_tc_ = f.timecode->to_string();
    } else {
        intervals_.push_back(f.receive_time_s - last_t_);
    }
    last_t_ = f.receive_time_s;
    last_index_ = f.index;
    if (f.timecode) last_tc_ = f.timecode->to_string();
    for (std::size_t i = 0; i < occluded_.size(); ++i)
        if (static_cast<int>(i) >= f.size() || !f.valid(static_cast<int>(i))) ++occluded_[i];
    ++frames_;
}

FeedSummary FeedMonitor::summary(const ClientStats& client, double source_rate_hz) const {
    FeedSummary s;
    s.frames = frames_;
    s.first_index = first_index_;
    s.last_index = last_index_;
    s.seconds = frames_ > 1 ? last_t_ - first_t_ : 0;
    s.rate_hz = s.seconds > 0 ? static_cast<double>(frames_ - 1) / s.seconds : 0;
    s.source_rate_hz = source_rate_hz;
    s.client = client;
    std::vector<double> ms(intervals_.size()), jit(intervals_.size());
    for (std::size_t i = 0; i < intervals_.size(); ++i) {
        ms[i] = intervals_[i] * 1e3;
        jit[i] = source_rate_hz > 0 ? std::abs(ms[i] - 1e3 / source_rate_hz) : 0;
    }
    s.interval_p50_ms = percentile(ms, 0.5);
    s.interval_p99_ms = percentile(ms, 0.99);
    s.jitter_p50_ms = percentile(jit, 0.5);
    s.jitter_p99_ms = percentile(jit, 0.99);
    s.latency_ms = client.ping_rtt_ms / 2;
    s.first_timecode = first_tc_;
    s.last_timecode = last_tc_;
    s.markers = names_;
    s.occluded_percent.resize(names_.size());
    for (std::size_t i = 0; i < names_.size(); ++i)
        s.occluded_percent[i] = frames_ > 0 ? 100.0 * static_cast<double>(occluded_[i]) / static_cast<double>(frames_) : 0;
    return s;
}

std::string summary_line(const FeedSummary& s) {
    double occ = 0;
    for (double v : s.occluded_percent) occ += v;
    if (!s.occluded_percent.empty()) occ /= static_cast<double>(s.occluded_percent.size());
    char buf[512];
    std::snprintf(buf, sizeof buf,
                  "%lld frames (%lld..%lld), %.2f Hz achieved of %.2f Hz, %llu dropped, %llu duplicate, "
                  "%llu out of order, %llu reconnects, %zu markers, %.1f%% occluded, jitter p50 %.3f ms "
                  "p99 %.3f ms, latency ~%.3f ms",
                  static_cast<long long>(s.frames), static_cast<long long>(s.first_index),
                  static_cast<long long>(s.last_index), s.rate_hz, s.source_rate_hz,
                  static_cast<unsigned long long>(s.client.dropped),
                  static_cast<unsigned long long>(s.client.duplicates),
                  static_cast<unsigned long long>(s.client.out_of_order),
                  static_cast<unsigned long long>(s.client.connects > 0 ? s.client.connects - 1 : 0),
                  s.markers.size(), occ, s.jitter_p50_ms, s.jitter_p99_ms, s.latency_ms);
    return buf;
}

std::string summary_json(const FeedSummary& s) {
    nlohmann::json j;
    j["frames"] = s.frames;
    j["first_frame"] = s.first_index;
    j["last_frame"] = s.last_index;
    j["seconds"] = s.seconds;
    j["rate_hz"] = s.rate_hz;
    j["source_rate_hz"] = s.source_rate_hz;
    j["dropped"] = s.client.dropped;
    j["duplicates"] = s.client.duplicates;
    j["out_of_order"] = s.client.out_of_order;
    j["malformed"] = s.client.malformed;
    j["malformed_samples"] = s.client.malformed_samples;
    j["connects"] = s.client.connects;
    j["disconnects"] = s.client.disconnects;
    j["reconnect_gaps"] = s.client.gaps;
    j["restarts"] = s.client.restarts;
    j["segments"] = s.frames > 0 ? s.client.restarts + 1 : 0;
    j["outage_s"] = s.client.outage_s;
    j["queue_overflows"] = s.client.queue_overflows;
    j["packets"] = s.client.packets;
    j["bytes"] = s.client.bytes;
    j["interval_ms"] = {{"p50", s.interval_p50_ms}, {"p99", s.interval_p99_ms}};
    j["jitter_ms"] = {{"p50", s.jitter_p50_ms}, {"p99", s.jitter_p99_ms}};
    j["latency_ms"] = s.latency_ms;
    j["ping_rtt_ms"] = s.client.ping_rtt_ms;
    j["first_timecode"] = s.first_timecode;
    j["last_timecode"] = s.last_timecode;
    j["unlabeled_last"] = s.unlabeled_last;
    nlohmann::json occ = nlohmann::json::object();
    for (std::size_t i = 0; i < s.markers.size(); ++i) occ[s.markers[i]] = s.occluded_percent[i];
    j["occluded_percent"] = occ;
    return j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
}

}  // namespace mofrag::capture
