#include "synth/synthesize.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/error.h"
#include "synth/phones.h"
#include "synth/warp.h"

namespace mofrag::synth {

bool SynthOptions::valid(std::string* why) const {
    auto fail = [why](const std::string& m) {
        if (why) *why = m;
        return false;
    };
    if (!(rate_hz >= 0) || !std::isfinite(rate_hz) || rate_hz > 10000) return fail("output rate must be in (0, 10000] Hz");
    if (!(blend_decay > 0) || !std::isfinite(blend_decay)) return fail("blend decay must be > 0");
    if (context_frames < 2 || context_frames > 1000) return fail("context frames must be in [2, 1000]");
    if (frame_count < 0) return fail("frame count must be ≥ 0");
    std::string w;
    if (!selection.valid(&w)) return fail(w);
    if (!rbf.valid(&w)) return fail(w);
    return true;
}

namespace {

std::string unit_kind(const CorpusTake& t, int first, int length) {
    if (length == 1) return "phone";
    if (length == static_cast<int>(t.phones.size())) return "sentence";
    if (length == 2) return "diphone";
    // Interior phones (the end phones are only half used) decide what the fragment spans.
    const double lo = t.phones[static_cast<size_t>(first)].end_s;
    const double hi = t.phones[static_cast<size_t>(first + length - 1)].start_s;
    for (const auto& w : t.words)
        if (w.start_s >= lo - 1e-6 && w.end_s <= hi + 1e-6) return "words";
    for (int k = first + 1; k < first + length - 1; ++k)
        if (is_syllable_nucleus(t.phones[static_cast<size_t>(k)].label)) return "syllables";
    return "phones";
}

}  // namespace

SynthResult synthesize(const UnitDatabase& db, const tts::Utterance& target, const SynthOptions& options) {
    std::string why;
    if (!options.valid(&why)) throw UsageError(why);
    if (db.take_count() == 0) throw Error("the unit database is empty");
    const std::vector<PhoneSegment> phones = tile_phones(target.phones, 0);
    if (phones.empty()) throw Error("the target has no phones");
    const double rate = options.rate_hz > 0 ? options.rate_hz : db.rate_hz();
    std::vector<StandIn> stand_ins;
    const auto units = select_units(db, phones, target.words, options.select, options.selection, &stand_ins);
    const int K = static_cast<int>(units.size());
    const double t_end = phones.back().end_s;
    const double duration = target.audio.samples.empty() ? t_end : target.audio.duration_s();
    const int F = options.frame_count > 0 ? options.frame_count
                                          : std::max(1, static_cast<int>(std::lround(duration * rate)));
    const double frac = options.selection.overlap_fraction;

    // Join centres and widths: J[k], W[k] between unit k-1 and k (k = 1..K-1).
    const double inf = std::numeric_limits<double>::infinity();
    std::vector<double> J(static_cast<size_t>(K) + 1), W(static_cast<size_t>(K) + 1, 0.0);
    J[0] = -inf;
    J[static_cast<size_t>(K)] = inf;
    for (int k = 1; k < K; ++k) {
        const auto& prev = units[static_cast<size_t>(k - 1)];
        const auto& cur = units[static_cast<size_t>(k)];
        const auto& ph = phones[static_cast<size_t>(cur.target_first)];
        if (cur.target_first == prev.target_first + prev.length - 1) {
            J[static_cast<size_t>(k)] = 0.5 * (ph.start_s + ph.end_s);
            W[static_cast<size_t>(k)] = frac * ph.duration();
        } else {
            const auto& pl = phones[static_cast<size_t>(prev.target_first + prev.length - 1)];
            J[static_cast<size_t>(k)] = ph.start_s;
            W[static_cast<size_t>(k)] = frac * std::min(ph.duration(), pl.duration());
        }
    }

    SynthResult result;
    result.stand_ins = std::move(stand_ins);
    const int D = 3 * db.layout().size();
    Eigen::MatrixXd out = Eigen::MatrixXd::Zero(F, D);
    const double src_rate = db.rate_hz();
    for (int k = 0; k < K; ++k) {
        const auto& u = units[static_cast<size_t>(k)];
        const auto& src = db.takes()[static_cast<size_t>(u.source.take)];
        // Alignment: the fragment's phone boundaries onto the target's.
        std::vector<double> ks, kt;
        for (int j = 0; j <= u.length; ++j) {
            const auto& sp = src.phones[static_cast<size_t>(u.source.first_phone + std::min(j, u.length - 1))];
            const auto& tp = phones[static_cast<size_t>(u.target_first + std::min(j, u.length - 1))];
            ks.push_back(j < u.length ? sp.start_s : sp.end_s);
            kt.push_back(j < u.length ? tp.start_s : tp.end_s);
        }
        const TimeWarp warp(std::move(ks), std::move(kt));
        const double span = static_cast<double>(F) + 1;  // frames; keeps ±inf out of the casts
        const double lo_f = std::clamp((J[static_cast<size_t>(k)] - 0.5 * W[static_cast<size_t>(k)]) * rate, -1.0, span);
        const double hi_f = std::clamp((J[static_cast<size_t>(k) + 1] + 0.5 * W[static_cast<size_t>(k) + 1]) * rate, -1.0, span);
        const int n0 = std::max(0, static_cast<int>(std::ceil(lo_f - 1e-9)));
        const int n1 = std::min(F - 1, static_cast<int>(std::floor(hi_f + 1e-9)));
        if (n1 < n0) continue;
        // Source frames covering the window plus context frames either side.
        const double s_lo = warp.to_source(static_cast<double>(n0) / rate);
        const double s_hi = warp.to_source(static_cast<double>(n1) / rate);
        const auto frames = static_cast<int>(src.X.rows());
        const int f0 = std::clamp(static_cast<int>(std::floor(s_lo * src_rate)) - options.context_frames, 0, frames - 1);
        const int f1 = std::clamp(static_cast<int>(std::ceil(s_hi * src_rate)) + options.context_frames, f0, frames - 1);
        Eigen::VectorXd tau(f1 - f0 + 1);
        for (int f = f0; f <= f1; ++f) tau[f - f0] = warp.to_target(static_cast<double>(f) / src_rate);
        Eigen::VectorXd query(n1 - n0 + 1);
        for (int n = n0; n <= n1; ++n) query[n - n0] = static_cast<double>(n) / rate;
        const Eigen::MatrixXd Y = rbf_resample(tau, src.X.middleRows(f0, f1 - f0 + 1), query, options.rbf);
        // Blend: weight g rising over the left join, 1 − g falling over the right one.
        for (int n = n0; n <= n1; ++n) {
            const double t = static_cast<double>(n) / rate;
            double w = 1;
            if (k > 0) {
                const double c = J[static_cast<size_t>(k)], wd = W[static_cast<size_t>(k)];
                w *= wd > 0 ? blend_weight(options.blend, (t - (c - 0.5 * wd)) / wd, options.blend_decay) : (t >= c ? 1.0 : 0.0);
            }
            if (k + 1 < K) {
                const double c = J[static_cast<size_t>(k) + 1], wd = W[static_cast<size_t>(k) + 1];
                w *= 1 - (wd > 0 ? blend_weight(options.blend, (t - (c - 0.5 * wd)) / wd, options.blend_decay)
                                 : (t >= c ? 1.0 : 0.0));
            }
            if (w > 0) out.row(n) += w * Y.row(n - n0);
        }
        UnitUse use;
        use.take = src.name;
        use.take_index = u.source.take;
        use.source_first_phone = u.source.first_phone;
        use.target_first_phone = u.target_first;
        for (int j = 0; j < u.length; ++j) use.phones.push_back(src.phones[static_cast<size_t>(u.source.first_phone + j)].label);
        use.kind = unit_kind(src, u.source.first_phone, u.length);
        use.target_start_s = std::max(0.0, J[static_cast<size_t>(k)]);
        use.target_end_s = std::min(std::max(t_end, duration), J[static_cast<size_t>(k) + 1]);
        use.source_start_s = warp.to_source(use.target_start_s);
        use.source_end_s = warp.to_source(use.target_end_s);
        use.target_cost = u.target_cost;
        use.join_cost = u.join_cost;
        result.units.push_back(std::move(use));
        if (k > 0) {
            result.join_times_s.push_back(J[static_cast<size_t>(k)]);
            result.join_widths_s.push_back(W[static_cast<size_t>(k)]);
        }
    }

    Take& take = result.take;
    take.layout = db.layout();
    take.rate_hz = rate;
    take.first_frame = 1;
    take.frames.reserve(static_cast<size_t>(F));
    const int M = db.layout().size();
    for (int n = 0; n < F; ++n) {
        MarkerFrame f(M);
        f.index = n;
        f.source_time_s = f.receive_time_s = static_cast<double>(n) / rate;
        for (int i = 0; i < M; ++i) f.set(i, out.block<1, 3>(n, 3 * i).transpose());
        take.frames.push_back(std::move(f));
    }
    take.phones = phones;
    take.words = target.words;
    if (!target.audio.samples.empty()) take.audio = target.audio;
    take.metadata["source"] = "mofrag synth";
    if (!target.text.empty()) take.metadata["text"] = target.text;
    return result;
}

}  // namespace mofrag::synth
