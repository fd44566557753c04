#include "synth/realism.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <nlohmann/json.hpp>

#include "core/error.h"

namespace mofrag::synth {

namespace {

/// Linear interpolation of a curve at t, held at its ends.
double sample(const ApertureCurve& c, double t) {
    const auto& T = c.time_s;
    if (t <= T.front()) return c.value_mm.front();
    if (t >= T.back()) return c.value_mm.back();
    const auto hi = static_cast<size_t>(std::upper_bound(T.begin(), T.end(), t) - T.begin());
    const size_t lo = hi - 1;
    const double u = (t - T[lo]) / (T[hi] - T[lo]);
    return (1 - u) * c.value_mm[lo] + u * c.value_mm[hi];
}

/// Piecewise-linear map through knots (x increasing), extrapolated with the end segments.
double warp(const std::vector<std::pair<double, double>>& knots, double x) {
    size_t hi = 1;
    while (hi + 1 < knots.size() && knots[hi].first < x) ++hi;
    const auto& [x0, y0] = knots[hi - 1];
    const auto& [x1, y1] = knots[hi];
    return y0 + (x - x0) * (y1 - y0) / (x1 - x0);
}

struct Stats {
    double mean = 0, sd = 0, min = 0, max = 0;
};

Stats stats(const Eigen::VectorXd& v) {
    Stats s;
    s.mean = v.mean();
    s.sd = std::sqrt((v.array() - s.mean).square().mean());
    s.min = v.minCoeff();
    s.max = v.maxCoeff();
    return s;
}

double pearson(const Eigen::VectorXd& a, const Eigen::VectorXd& b) {
    const Eigen::ArrayXd da = a.array() - a.mean(), db = b.array() - b.mean();
    const double den = std::sqrt(da.square().sum() * db.square().sum());
    return den > 0 ? (da * db).sum() / den : 0.0;
}

/// Indices (i in a, j in b) of a longest common subsequence of the normalised labels.
std::vector<std::pair<size_t, size_t>> matched_words(const std::vector<WordSegment>& a,
                                                     const std::vector<WordSegment>& b) {
    std::vector<std::string> na, nb;
    for (const auto& w : a) na.push_back(normalised_word(w.label));
    for (const auto& w : b) nb.push_back(normalised_word(w.label));
    const size_t n = na.size(), m = nb.size();
    std::vector<std::vector<int>> L(n + 1, std::vector<int>(m + 1, 0));
    for (size_t i = n; i-- > 0;)
        for (size_t j = m; j-- > 0;)
            L[i][j] = !na[i].empty() && na[i] == nb[j] ? L[i + 1][j + 1] + 1 : std::max(L[i + 1][j], L[i][j + 1]);
    std::vector<std::pair<size_t, size_t>> out;
    for (size_t i = 0, j = 0; i < n && j < m;) {
        if (!na[i].empty() && na[i] == nb[j]) {
            out.emplace_back(i++, j++);
        } else if (L[i + 1][j] >= L[i][j + 1]) {
            ++i;
        } else {
            ++j;
        }
    }
    return out;
}

}  // namespace

std::string normalised_word(const std::string& word) {
    std::string s;
    for (unsigned char c : word)
        if (std::isalnum(c) || c == '\'') s += static_cast<char>(std::tolower(c));
    return s;
}

ApertureCurve lip_aperture(const Take& take, const std::string& upper, const std::string& lower) {
    const auto iu = take.layout.index_of(upper), il = take.layout.index_of(lower);
    if (!iu || !il) {
        std::string names;
        for (const auto& n : take.layout.names()) names += (names.empty() ? "" : " ") + n;
        throw Error("lip aperture: no marker " + (!iu ? upper : lower) + " in the take (markers: " + names + ")");
    }
    ApertureCurve c;
    for (size_t n = 0; n < take.frames.size(); ++n) {
        const MarkerFrame& f = take.frames[n];
        if (f.size() != take.marker_count() || !f.valid(*iu) || !f.valid(*il)) {
            ++c.frames_unseen;
            continue;
        }
        c.time_s.push_back(static_cast<double>(n) / take.rate_hz);
        c.value_mm.push_back((f.P.row(*iu) - f.P.row(*il)).norm());
    }
    if (c.time_s.size() < 2)
        throw Error("lip aperture: fewer than two frames see both " + upper + " and " + lower);
    return c;
}

std::optional<std::pair<std::string, std::string>> lip_marker_pair(
    const Take& take, const std::vector<std::pair<std::string, std::string>>& candidates) {
    for (const auto& c : candidates)
        if (take.layout.index_of(c.first) && take.layout.index_of(c.second)) return c;
    return std::nullopt;
}

bool RealismOptions::valid(std::string* why) const {
    auto no = [&](const char* m) {
        if (why) *why = m;
        return false;
    };
    if (!(rate_hz > 0) || !std::isfinite(rate_hz)) return no("realism: the resampling rate must be > 0 Hz");
    if (!(max_lag_s >= 0) || !std::isfinite(max_lag_s)) return no("realism: the lag search must be >= 0 s");
    return true;
}

RealismScore realism(const ApertureCurve& reference, const std::vector<WordSegment>& reference_words,
                     const ApertureCurve& take, const std::vector<WordSegment>& take_words,
                     const RealismOptions& options) {
    std::string why;
    if (!options.valid(&why)) throw UsageError(why);
    if (reference.time_s.size() < 2 || take.time_s.size() < 2)
        throw Error("realism: an aperture curve has fewer than two samples");
    RealismScore s;
    s.words_reference = static_cast<int>(reference_words.size());
    s.words_take = static_cast<int>(take_words.size());
    s.frames_unseen_reference = reference.frames_unseen;
    s.frames_unseen_take = take.frames_unseen;
    const auto pairs = matched_words(reference_words, take_words);
    s.words_matched = static_cast<int>(pairs.size());
    if (pairs.size() < 2)
        throw Error("realism: " + std::to_string(pairs.size()) + " of the reference's " +
                    std::to_string(reference_words.size()) + " words found in the take (need 2 to map the timelines)");
    std::vector<std::pair<double, double>> knots;
    auto add = [&](double x, double y) {
        if (knots.empty() || (x > knots.back().first && y > knots.back().second)) knots.emplace_back(x, y);
    };
    for (const auto& [i, j] : pairs) {
        add(reference_words[i].start_s, take_words[j].start_s);
        add(reference_words[i].end_s, take_words[j].end_s);
    }
    if (knots.size() < 2) throw Error("realism: the matched words do not advance on both timelines");
    const double t0 = knots.front().first, t1 = knots.back().first;
    s.span_reference_s = t1 - t0;
    s.span_take_s = knots.back().second - knots.front().second;
    const int n = static_cast<int>(std::floor(s.span_reference_s * options.rate_hz)) + 1;
    if (n < 3) throw Error("realism: the matched words span fewer than 3 samples");
    s.samples = n;
    Eigen::VectorXd a(n), tau(n);
    for (int k = 0; k < n; ++k) {
        const double t = t0 + k / options.rate_hz;
        a(k) = sample(reference, t);
        tau(k) = warp(knots, t);
    }
    auto take_at = [&](double shift_s) {
        Eigen::VectorXd b(n);
        for (int k = 0; k < n; ++k) b(k) = sample(take, tau(k) + shift_s);
        return b;
    };
    const Eigen::VectorXd b = take_at(0);
    const Stats sa = stats(a), sb = stats(b);
    if (!(sa.sd > 0)) throw Error("realism: the reference's aperture is constant over the matched words");
    if (!(sb.sd > 0)) throw Error("realism: the take's aperture is constant over the matched words");
    s.r = pearson(a, b);
    s.r_best_lag = s.r;
    const int steps = static_cast<int>(std::floor(options.max_lag_s * options.rate_hz + 1e-9));
    for (int k = -steps; k <= steps; ++k) {
        const double lag = k / options.rate_hz;
        const double r = pearson(a, take_at(lag));
        if (r > s.r_best_lag) s.r_best_lag = r, s.best_lag_s = lag;
    }
    s.reference_mean_mm = sa.mean, s.reference_sd_mm = sa.sd, s.reference_min_mm = sa.min, s.reference_max_mm = sa.max;
    s.take_mean_mm = sb.mean, s.take_sd_mm = sb.sd, s.take_min_mm = sb.min, s.take_max_mm = sb.max;
    return s;
}

std::string realism_json(const RealismScore& s) {
    const nlohmann::json j = {{"r", s.r},
                              {"best_lag_s", s.best_lag_s},
                              {"r_best_lag", s.r_best_lag},
                              {"samples", s.samples},
                              {"words_matched", s.words_matched},
                              {"words_reference", s.words_reference},
                              {"words_take", s.words_take},
                              {"frames_unseen_reference", s.frames_unseen_reference},
                              {"frames_unseen_take", s.frames_unseen_take},
                              {"span_reference_s", s.span_reference_s},
                              {"span_take_s", s.span_take_s},
                              {"reference_mean_mm", s.reference_mean_mm},
                              {"reference_sd_mm", s.reference_sd_mm},
                              {"reference_min_mm", s.reference_min_mm},
                              {"reference_max_mm", s.reference_max_mm},
                              {"take_mean_mm", s.take_mean_mm},
                              {"take_sd_mm", s.take_sd_mm},
                              {"take_min_mm", s.take_min_mm},
                              {"take_max_mm", s.take_max_mm}};
    return j.dump();
}

}  // namespace mofrag::synth
