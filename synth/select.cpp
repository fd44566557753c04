#include "synth/select.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>

#include "core/error.h"
#include "synth/phones.h"

namespace mofrag::synth {

std::string_view select_name(SelectMethod m) { return m == SelectMethod::Viterbi ? "viterbi" : "greedy"; }

std::optional<SelectMethod> select_from_name(std::string_view name) {
    if (name == "greedy") return SelectMethod::Greedy;
    if (name == "viterbi") return SelectMethod::Viterbi;
    return std::nullopt;
}

bool SelectionOptions::valid(std::string* why) const {
    auto fail = [why](const char* m) {
        if (why) *why = m;
        return false;
    };
    for (double w : {duration_weight, context_weight, join_position_weight, join_velocity_weight, unit_weight})
        if (!(w >= 0) || !std::isfinite(w)) return fail("selection weights must be finite and ≥ 0");
    if (max_candidates < 1) return fail("max_candidates must be ≥ 1");
    if (max_scan < max_candidates) return fail("max_scan must be ≥ max_candidates");
    if (!(overlap_fraction >= 0 && overlap_fraction <= 1)) return fail("overlap fraction must be in [0, 1]");
    return true;
}

std::vector<std::int32_t> target_ids(const UnitDatabase& db, const std::vector<PhoneSegment>& phones) {
    std::vector<std::int32_t> ids;
    ids.reserve(phones.size());
    for (const auto& p : phones) ids.push_back(db.phone_id(normalise_phone(p.label)));
    return ids;
}

namespace {

double context_mismatch(const UnitDatabase& db, int source_id, int target_id, bool source_has, bool target_has) {
    if (!target_has) return source_has ? 0.25 : 0.0;
    if (!source_has) return 1.0;  // no real context frames on that side
    if (source_id == target_id) return 0.0;
    if (target_id < 0) return 1.0;
    const int a = viseme_class(db.phone_name(source_id)), b = viseme_class(db.phone_name(target_id));
    return (a >= 0 && a == b) ? 0.5 : 1.0;
}

std::string word_at(const std::vector<WordSegment>& words, double t) {
    for (const auto& w : words)
        if (t >= w.start_s - 1e-9 && t <= w.end_s + 1e-9) return w.label;
    return {};
}

std::string in_word(const std::vector<WordSegment>& words, const PhoneSegment& a, const PhoneSegment* b) {
    std::string w = word_at(words, 0.5 * (a.start_s + a.end_s));
    if (b) {
        const std::string w2 = word_at(words, 0.5 * (b->start_s + b->end_s));
        if (w.empty()) w = w2;
        else if (!w2.empty() && w2 != w) w += " " + w2;
    }
    return w.empty() ? std::string() : " (in \"" + w + "\")";
}

// Position and velocity of a source phone's middle, seen through the warp onto target phone
// of duration dt: samples at the join centre and ± half the overlap (target time).
struct JoinFeature {
    Eigen::VectorXd x;  // 3 samples × join columns
    Eigen::VectorXd v;  // velocity at the centre, mm/s in target time
};

Eigen::VectorXd sample_row(const CorpusTake& t, const std::vector<int>& cols, double time_s, double rate) {
    const double f = std::clamp(time_s * rate, 0.0, static_cast<double>(t.X.rows() - 1));
    const auto i0 = static_cast<Eigen::Index>(std::floor(f));
    const auto i1 = std::min<Eigen::Index>(i0 + 1, t.X.rows() - 1);
    const double a = f - static_cast<double>(i0);
    Eigen::VectorXd out(static_cast<Eigen::Index>(cols.size()));
    for (size_t c = 0; c < cols.size(); ++c)
        out[static_cast<Eigen::Index>(c)] = (1 - a) * t.X(i0, cols[c]) + a * t.X(i1, cols[c]);
    return out;
}

JoinFeature join_feature(const UnitDatabase& db, int take, int phone, double target_dur, double overlap_fraction) {
    const auto& t = db.takes()[static_cast<size_t>(take)];
    const auto& p = t.phones[static_cast<size_t>(phone)];
    const double ds = p.duration();
    const double scale = ds / target_dur;  // source seconds per target second
    const double mid = 0.5 * (p.start_s + p.end_s);
    const double half = 0.5 * overlap_fraction * target_dur * scale;
    const auto& cols = db.join_columns();
    const auto m = static_cast<Eigen::Index>(cols.size());
    JoinFeature f;
    f.x.resize(3 * m);
    f.x.segment(0, m) = sample_row(t, cols, mid - half, db.rate_hz());
    f.x.segment(m, m) = sample_row(t, cols, mid, db.rate_hz());
    f.x.segment(2 * m, m) = sample_row(t, cols, mid + half, db.rate_hz());
    const double h = 1.0 / db.rate_hz();
    f.v = (sample_row(t, cols, mid + h, db.rate_hz()) - sample_row(t, cols, mid - h, db.rate_hz())) / (2 * h) * scale;
    return f;
}

double join_cost(const UnitDatabase& db, const JoinFeature& a, const JoinFeature& b, const SelectionOptions& o) {
    const double dp = std::sqrt((a.x - b.x).squaredNorm() / static_cast<double>(std::max<Eigen::Index>(1, a.x.size())));
    const double dv = std::sqrt((a.v - b.v).squaredNorm() / static_cast<double>(std::max<Eigen::Index>(1, a.v.size())));
    return o.join_position_weight * dp / db.position_scale() + o.join_velocity_weight * dv / db.velocity_scale();
}

struct Scored {
    Occurrence occ;
    double cost;
};

// The best `keep` occurrences (by target cost) of target phones [first, first + length).
std::vector<Scored> best_occurrences(const UnitDatabase& db, const std::vector<PhoneSegment>& phones,
                                     const std::vector<std::int32_t>& ids, SuffixArray::Range range, int first,
                                     int length, int keep, const SelectionOptions& o) {
    std::vector<Scored> out;
    for (const auto& occ : db.occurrences(range, o.max_scan))
        out.push_back({occ, target_cost(db, phones, ids, occ, first, length, o)});
    auto less = [](const Scored& a, const Scored& b) {
        if (a.cost != b.cost) return a.cost < b.cost;
        if (a.occ.take != b.occ.take) return a.occ.take < b.occ.take;
        return a.occ.first_phone < b.occ.first_phone;
    };
    if (static_cast<int>(out.size()) > keep) {
        std::partial_sort(out.begin(), out.begin() + keep, out.end(), less);
        out.resize(static_cast<size_t>(keep));
    } else {
        std::sort(out.begin(), out.end(), less);
    }
    return out;
}

std::vector<UnitChoice> greedy_segment(const UnitDatabase& db, const std::vector<PhoneSegment>& phones,
                                       const std::vector<std::int32_t>& ids, int a, int b,
                                       const SelectionOptions& o) {
    std::vector<UnitChoice> out;
    int i = a;
    while (true) {
        // FIND-UNIT: the longest corpus fragment matching target phones i.. (within segment).
        const auto ranges = db.prefix_ranges(std::span<const std::int32_t>(ids.data() + i, static_cast<size_t>(b - i + 1)));
        const int len = static_cast<int>(ranges.size());
        MOFRAG_ASSERT(len >= 1 && (len >= 2 || i == b));
        const auto best = best_occurrences(db, phones, ids, ranges.back(), i, len, 1, o);
        MOFRAG_ASSERT(!best.empty());
        // APPEND-UNIT
        out.push_back({best[0].occ, i, len, best[0].cost, 0.0});
        if (i + len - 1 >= b) break;
        i = i + len - 1;  // the next unit starts in the middle of this one's last phone
    }
    return out;
}

std::vector<UnitChoice> viterbi_segment(const UnitDatabase& db, const std::vector<PhoneSegment>& phones,
                                        const std::vector<std::int32_t>& ids, int a, int b,
                                        const SelectionOptions& o) {
    struct Node {
        UnitChoice u;
        double best = std::numeric_limits<double>::infinity();
        int back = -1;
    };
    std::vector<Node> nodes;
    std::vector<std::vector<int>> starting(static_cast<size_t>(b + 1)), ending(static_cast<size_t>(b + 1));
    if (a == b) return greedy_segment(db, phones, ids, a, b, o);
    for (int i = a; i < b; ++i) {
        const auto ranges = db.prefix_ranges(std::span<const std::int32_t>(ids.data() + i, static_cast<size_t>(b - i + 1)));
        for (int len = 2; len <= static_cast<int>(ranges.size()); ++len) {
            for (const auto& s : best_occurrences(db, phones, ids, ranges[static_cast<size_t>(len - 1)], i, len,
                                                  o.max_candidates, o)) {
                const int id = static_cast<int>(nodes.size());
                nodes.push_back({{s.occ, i, len, s.cost, 0.0}});
                starting[static_cast<size_t>(i)].push_back(id);
                ending[static_cast<size_t>(i + len - 1)].push_back(id);
            }
        }
    }
    for (int i = a; i < b; ++i) {
        auto& cur = starting[static_cast<size_t>(i)];
        if (cur.empty()) continue;
        if (i == a) {
            for (int c : cur) nodes[static_cast<size_t>(c)].best = nodes[static_cast<size_t>(c)].u.target_cost + o.unit_weight;
            continue;
        }
        // Predecessors ending at i, grouped by the source phone instance they end on: the join
        // cost depends only on that instance and on the successor's first phone instance.
        std::map<std::pair<int, int>, int> end_groups;  // instance -> best node ending on it
        for (int p : ending[static_cast<size_t>(i)]) {
            const auto& n = nodes[static_cast<size_t>(p)];
            if (!std::isfinite(n.best)) continue;
            const std::pair<int, int> key{n.u.source.take, n.u.source.first_phone + n.u.length - 1};
            auto it = end_groups.find(key);
            if (it == end_groups.end() || n.best < nodes[static_cast<size_t>(it->second)].best) end_groups[key] = p;
        }
        if (end_groups.empty()) continue;
        const double dt = phones[static_cast<size_t>(i)].duration();
        std::vector<JoinFeature> end_f;
        std::vector<std::pair<std::pair<int, int>, int>> ends(end_groups.begin(), end_groups.end());
        for (const auto& [key, node] : ends) end_f.push_back(join_feature(db, key.first, key.second, dt, o.overlap_fraction));
        std::map<std::pair<int, int>, std::pair<double, int>> start_best;  // instance -> (cost, pred)
        for (int c : cur) {
            auto& n = nodes[static_cast<size_t>(c)];
            const std::pair<int, int> key{n.u.source.take, n.u.source.first_phone};
            auto it = start_best.find(key);
            if (it == start_best.end()) {
                const JoinFeature sf = join_feature(db, key.first, key.second, dt, o.overlap_fraction);
                double best = std::numeric_limits<double>::infinity();
                int pred = -1;
                for (size_t e = 0; e < ends.size(); ++e) {
                    const double jc = ends[e].first == key ? 0.0 : join_cost(db, end_f[e], sf, o);
                    const double v = nodes[static_cast<size_t>(ends[e].second)].best + jc;
                    if (v < best) {
                        best = v;
                        pred = ends[e].second;
                    }
                }
                it = start_best.emplace(key, std::make_pair(best, pred)).first;
            }
            const auto [cost, pred] = it->second;
            const double jc = cost - nodes[static_cast<size_t>(pred)].best;
            n.best = cost + n.u.target_cost + o.unit_weight;
            n.back = pred;
            n.u.join_cost = jc;
        }
    }
    int last = -1;
    for (int e : ending[static_cast<size_t>(b)])
        if (std::isfinite(nodes[static_cast<size_t>(e)].best) &&
            (last < 0 || nodes[static_cast<size_t>(e)].best < nodes[static_cast<size_t>(last)].best))
            last = e;
    if (last < 0) return greedy_segment(db, phones, ids, a, b, o);  // cannot happen when diphones exist
    std::vector<UnitChoice> out;
    for (int n = last; n >= 0; n = nodes[static_cast<size_t>(n)].back) out.push_back(nodes[static_cast<size_t>(n)].u);
    std::reverse(out.begin(), out.end());
    return out;
}

}  // namespace

double target_cost(const UnitDatabase& db, const std::vector<PhoneSegment>& phones,
                   const std::vector<std::int32_t>& ids, Occurrence o, int first, int length,
                   const SelectionOptions& options) {
    const auto& src = db.takes()[static_cast<size_t>(o.take)];
    const auto src_ids = db.take_phone_ids(o.take);
    const int n = static_cast<int>(phones.size());
    double dur = 0;
    for (int k = 0; k < length; ++k) {
        const double ds = src.phones[static_cast<size_t>(o.first_phone + k)].duration();
        const double dt = phones[static_cast<size_t>(first + k)].duration();
        // The first and last phones are shared with the neighbouring units: half counts.
        const bool edge = (k == 0 && first > 0) || (k == length - 1 && first + length < n);
        dur += (edge ? 0.5 : 1.0) * std::abs(std::log(ds / dt));
    }
    const bool src_left = o.first_phone > 0, tgt_left = first > 0;
    const bool src_right = o.first_phone + length < static_cast<int>(src.phones.size()), tgt_right = first + length < n;
    const double left = context_mismatch(db, src_left ? src_ids[static_cast<size_t>(o.first_phone - 1)] : -1,
                                         tgt_left ? ids[static_cast<size_t>(first - 1)] : -1, src_left, tgt_left);
    const double right = context_mismatch(db, src_right ? src_ids[static_cast<size_t>(o.first_phone + length)] : -1,
                                          tgt_right ? ids[static_cast<size_t>(first + length)] : -1, src_right, tgt_right);
    return options.duration_weight * dur + options.context_weight * (left + right);
}

std::string StandIn::message() const {
    const std::string in = word.empty() ? std::string() : " (in \"" + word + "\")";
    if (kind == "phone") return "phone '" + missing + "'" + in + " never occurs in the corpus: '" + used + "' stands in";
    return "no diphone '" + missing + "'" + in + ": single-phone units joined at the boundary";
}

namespace {

// The corpus phone that stands in for `phone` (absent from the corpus): the most frequent of
// its viseme class, else of the nearest class (lips closest in shape); -1 when none.
int stand_in_phone(const UnitDatabase& db, const std::string& phone) {
    // Classes of viseme_class, and for each the classes nearest to it in lip shape.
    static const std::vector<std::vector<int>> kNear = {
        {0, 1, 2, 3},  // bilabial: labiodental, dental, alveolar
        {1, 0, 2, 3},  // labiodental
        {2, 3, 1, 4},  // dental
        {3, 2, 4, 5},  // alveolar
        {4, 3, 6, 5},  // post-alveolar (protruded): alveolar, rounded
        {5, 3, 4, 8},  // back consonants
        {6, 4, 8, 7},  // rounded vowels and glides
        {7, 8, 3, 6},  // spread vowels
        {8, 7, 6, 5},  // open vowels
        {9},           // silence
    };
    const int cls = viseme_class(phone);
    const std::vector<int> order = cls >= 0 && cls < static_cast<int>(kNear.size()) ? kNear[static_cast<size_t>(cls)]
                                                                                   : std::vector<int>{8, 7, 3};
    for (int c : order) {
        int best = -1;
        size_t best_count = 0;
        for (int id = 0; id < db.phone_count(); ++id) {
            if (viseme_class(db.phone_name(id)) != c) continue;
            const std::int32_t one[1] = {id};
            const size_t count = db.find(one).size();
            if (count > best_count) best = id, best_count = count;
        }
        if (best >= 0) return best;
    }
    return -1;
}

}  // namespace

std::vector<UnitChoice> select_units(const UnitDatabase& db, const std::vector<PhoneSegment>& phones,
                                     const std::vector<WordSegment>& words, SelectMethod method,
                                     const SelectionOptions& options, std::vector<StandIn>* stand_ins) {
    std::string why;
    if (!options.valid(&why)) throw UsageError(why);
    if (phones.empty()) throw Error("the target has no phones");
    for (const auto& p : phones)
        if (!(p.end_s > p.start_s)) throw Error("target phone '" + p.label + "' has no duration");
    auto ids = target_ids(db, phones);
    const int n = static_cast<int>(ids.size());
    auto word_of = [&](int i, const PhoneSegment* next) {
        const std::string w = in_word(words, phones[static_cast<size_t>(i)], next);
        return w.empty() ? w : w.substr(6, w.size() - 8);  // ' (in "W")' -> W
    };
    for (int i = 0; i < n; ++i) {
        if (ids[static_cast<size_t>(i)] >= 0) continue;
        const std::string name = normalise_phone(phones[static_cast<size_t>(i)].label);
        const int sub = options.missing == MissingDiphone::Error ? -1 : stand_in_phone(db, name);
        if (sub < 0)
            throw Error("phone '" + name + "'" + in_word(words, phones[static_cast<size_t>(i)], nullptr) +
                        " never occurs in the corpus: no unit can cover it" +
                        (options.missing == MissingDiphone::Error ? " (without --missing error, a phone of the same viseme class stands in)"
                                                                 : ""));
        ids[static_cast<size_t>(i)] = sub;
        if (stand_ins) stand_ins->push_back({"phone", name, db.phone_name(sub), word_of(i, nullptr), i});
    }
    // Cut the target where a diphone is missing (or refuse, naming it).
    std::vector<int> cuts;  // segment boundaries: phones [cuts[k], cuts[k+1]-1]
    cuts.push_back(0);
    for (int i = 0; i + 1 < n; ++i) {
        const std::int32_t pair[2] = {ids[static_cast<size_t>(i)], ids[static_cast<size_t>(i + 1)]};
        if (db.index().find(pair).empty()) {
            if (options.missing == MissingDiphone::Error)
                throw Error("the corpus has no diphone '" + db.phone_name(pair[0]) + "-" + db.phone_name(pair[1]) + "'" +
                            in_word(words, phones[static_cast<size_t>(i)], &phones[static_cast<size_t>(i + 1)]) +
                            ": record a take containing it, or leave out --missing error (single-phone units then join there)");
            if (stand_ins)
                stand_ins->push_back({"diphone", db.phone_name(pair[0]) + "-" + db.phone_name(pair[1]),
                                      db.phone_name(pair[0]) + " | " + db.phone_name(pair[1]),
                                      word_of(i, &phones[static_cast<size_t>(i + 1)]), i});
            cuts.push_back(i + 1);
        }
    }
    cuts.push_back(n);
    std::vector<UnitChoice> out;
    for (size_t k = 0; k + 1 < cuts.size(); ++k) {
        const int a = cuts[k], b = cuts[k + 1] - 1;
        auto seg = method == SelectMethod::Viterbi ? viterbi_segment(db, phones, ids, a, b, options)
                                                   : greedy_segment(db, phones, ids, a, b, options);
        out.insert(out.end(), seg.begin(), seg.end());
    }
    // Join costs of the chosen sequence (for reports; Viterbi already has them).
    for (size_t k = 1; k < out.size(); ++k) {
        const auto& p = out[k - 1];
        auto& c = out[k];
        if (c.target_first != p.target_first + p.length - 1) {
            c.join_cost = 0;  // a boundary join at a missing diphone
            continue;
        }
        const int i = c.target_first;
        const double dt = phones[static_cast<size_t>(i)].duration();
        if (p.source.take == c.source.take && p.source.first_phone + p.length - 1 == c.source.first_phone) {
            c.join_cost = 0;
            continue;
        }
        c.join_cost = join_cost(db, join_feature(db, p.source.take, p.source.first_phone + p.length - 1, dt, options.overlap_fraction),
                                join_feature(db, c.source.take, c.source.first_phone, dt, options.overlap_fraction), options);
    }
    return out;
}

}  // namespace mofrag::synth
