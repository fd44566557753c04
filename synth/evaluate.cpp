#include "synth/evaluate.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>

#include "core/error.h"
#include "synth/phones.h"

namespace mofrag::synth {

// ---------------------------------------------------------------------------------------
// Baselines

PhoneTargets::PhoneTargets(const std::vector<const CorpusTake*>& takes, double rate_hz) {
    std::vector<Eigen::VectorXd> sum, sq;
    std::vector<int> count;
    Eigen::VectorXd all_sum;
    int all_count = 0;
    for (const auto* t : takes) {
        if (all_sum.size() == 0) all_sum = Eigen::VectorXd::Zero(t->X.cols());
        for (const auto& p : t->phones) {
            const int f = std::clamp(static_cast<int>(std::lround(0.5 * (p.start_s + p.end_s) * rate_hz)), 0,
                                     static_cast<int>(t->X.rows()) - 1);
            const Eigen::VectorXd x = t->X.row(f).transpose();
            int k = find(p.label);
            if (k < 0) {
                k = static_cast<int>(names_.size());
                names_.push_back(p.label);
                sum.push_back(Eigen::VectorXd::Zero(x.size()));
                sq.push_back(Eigen::VectorXd::Zero(x.size()));
                count.push_back(0);
            }
            sum[static_cast<size_t>(k)] += x;
            sq[static_cast<size_t>(k)] += x.cwiseProduct(x);
            ++count[static_cast<size_t>(k)];
            all_sum += x;
            ++all_count;
        }
    }
    if (names_.empty()) throw Error("no phones to learn viseme targets from");
    neutral_ = all_sum / all_count;
    std::vector<double> spread;
    for (size_t k = 0; k < names_.size(); ++k) {
        pose_.push_back(sum[k] / count[k]);
        const Eigen::VectorXd var = sq[k] / count[k] - pose_[k].cwiseProduct(pose_[k]);
        spread.push_back(std::sqrt(std::max(0.0, var.mean())));
    }
    std::vector<double> sorted = spread;
    std::sort(sorted.begin(), sorted.end());
    const double median = std::max(1e-6, sorted[sorted.size() / 2]);
    for (double s : spread) alpha_.push_back(1.0 / (0.25 + s / median));  // consistent phones dominate
    const int pau = find("pau");
    if (pau >= 0) neutral_ = pose_[static_cast<size_t>(pau)];
}

int PhoneTargets::find(const std::string& phone) const {
    for (size_t k = 0; k < names_.size(); ++k)
        if (names_[k] == phone) return static_cast<int>(k);
    return -1;
}

Eigen::MatrixXd PhoneTargets::viseme(const std::vector<PhoneSegment>& phones, int frames, double rate_hz) const {
    std::vector<double> c;
    std::vector<Eigen::VectorXd> key;
    for (const auto& p : phones) {
        c.push_back(0.5 * (p.start_s + p.end_s));
        const int k = find(normalise_phone(p.label));
        key.push_back(k >= 0 ? pose_[static_cast<size_t>(k)] : neutral_);
    }
    Eigen::MatrixXd X(frames, neutral_.size());
    size_t j = 0;
    for (int n = 0; n < frames; ++n) {
        const double t = n / rate_hz;
        while (j + 1 < c.size() && c[j + 1] <= t) ++j;
        if (c.empty()) X.row(n) = neutral_.transpose();
        else if (t <= c.front()) X.row(n) = key.front().transpose();
        else if (j + 1 >= c.size()) X.row(n) = key.back().transpose();
        else {
            const double u = (t - c[j]) / (c[j + 1] - c[j]);
            X.row(n) = ((1 - u) * key[j] + u * key[j + 1]).transpose();
        }
    }
    return X;
}

Eigen::MatrixXd PhoneTargets::dominance(const std::vector<PhoneSegment>& phones, int frames, double rate_hz) const {
    Eigen::MatrixXd X = Eigen::MatrixXd::Zero(frames, neutral_.size());
    for (int n = 0; n < frames; ++n) {
        const double t = n / rate_hz;
        double wsum = 0;
        for (const auto& p : phones) {
            const double c = 0.5 * (p.start_s + p.end_s);
            if (std::abs(t - c) > 1.0) continue;
            const int k = find(normalise_phone(p.label));
            const double a = k >= 0 ? alpha_[static_cast<size_t>(k)] : 0.5;
            const double theta = 2.0 / (p.duration() + 0.04);
            const double w = a * std::exp(-theta * std::abs(t - c));
            X.row(n) += w * (k >= 0 ? pose_[static_cast<size_t>(k)] : neutral_).transpose();
            wsum += w;
        }
        if (wsum > 0) X.row(n) /= wsum;
        else X.row(n) = neutral_.transpose();
    }
    return X;
}

// ---------------------------------------------------------------------------------------
// Metrics

double dtw_error(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b, int band) {
    const int n = static_cast<int>(a.rows()), m = static_cast<int>(b.rows());
    if (n == 0 || m == 0) return 0;
    const int markers = static_cast<int>(a.cols() / 3);
    auto cost = [&](int i, int j) {
        double s = 0;
        for (int k = 0; k < markers; ++k) s += (a.block<1, 3>(i, 3 * k) - b.block<1, 3>(j, 3 * k)).norm();
        return s / markers;
    };
    band = std::max(band, std::abs(n - m) + 1);
    const double inf = std::numeric_limits<double>::infinity();
    // D holds (accumulated cost, path length) so the result is a per-step mean.
    std::vector<double> D(static_cast<size_t>(n) * m, inf);
    std::vector<int> L(static_cast<size_t>(n) * m, 0);
    auto at = [m](int i, int j) { return static_cast<size_t>(i) * m + j; };
    for (int i = 0; i < n; ++i) {
        const int jc = static_cast<int>(std::lround(static_cast<double>(i) * (m - 1) / std::max(1, n - 1)));
        for (int j = std::max(0, jc - band); j <= std::min(m - 1, jc + band); ++j) {
            const double c = cost(i, j);
            if (i == 0 && j == 0) {
                D[at(0, 0)] = c;
                L[at(0, 0)] = 1;
                continue;
            }
            double best = inf;
            int len = 0;
            auto take = [&](int pi, int pj) {
                if (pi < 0 || pj < 0) return;
                if (D[at(pi, pj)] < best) {
                    best = D[at(pi, pj)];
                    len = L[at(pi, pj)];
                }
            };
            take(i - 1, j - 1);
            take(i - 1, j);
            take(i, j - 1);
            if (best < inf) {
                D[at(i, j)] = best + c;
                L[at(i, j)] = len + 1;
            }
        }
    }
    const double total = D[at(n - 1, m - 1)];
    return std::isfinite(total) ? total / L[at(n - 1, m - 1)] : inf;
}

namespace {

struct Accumulator {
    double lve_sq = 0, lve_sum = 0, dtw_sum = 0;
    Eigen::VectorXd marker_sq;
    int frames = 0;
    double jump_sum = 0;
    int joins = 0;
    bool has_joins = false;

    void add(const Eigen::MatrixXd& Y, const Eigen::MatrixXd& T, const std::vector<int>& lips, int band) {
        const int markers = static_cast<int>(T.cols() / 3);
        if (marker_sq.size() == 0) marker_sq = Eigen::VectorXd::Zero(markers);
        for (int n = 0; n < T.rows(); ++n) {
            double lve = 0;
            for (int k = 0; k < markers; ++k) {
                const double e2 = (Y.block<1, 3>(n, 3 * k) - T.block<1, 3>(n, 3 * k)).squaredNorm();
                marker_sq[k] += e2;
            }
            for (int k : lips) lve = std::max(lve, (Y.block<1, 3>(n, 3 * k) - T.block<1, 3>(n, 3 * k)).norm());
            lve_sq += lve * lve;
            lve_sum += lve;
        }
        frames += static_cast<int>(T.rows());
        dtw_sum += dtw_error(Y, T, band) * static_cast<double>(T.rows());
    }
    MethodScore score() const {
        MethodScore s;
        if (frames == 0) return s;
        s.lve_rms_mm = std::sqrt(lve_sq / frames);
        s.lve_mean_mm = lve_sum / frames;
        s.rmse_mm = (marker_sq / frames).cwiseSqrt().mean();
        s.dtw_mm = dtw_sum / frames;
        s.frames = frames;
        s.joins = joins;
        if (has_joins) s.join_jump = joins > 0 ? jump_sum / joins : 0.0;
        return s;
    }
};

// Largest per-marker change of frame-to-frame velocity at frame n (mm per frame).
double velocity_change(const Eigen::MatrixXd& X, int n) {
    const int markers = static_cast<int>(X.cols() / 3);
    double best = 0;
    for (int k = 0; k < markers; ++k)
        best = std::max(best, (X.block<1, 3>(n + 1, 3 * k) - 2 * X.block<1, 3>(n, 3 * k) + X.block<1, 3>(n - 1, 3 * k)).norm());
    return best;
}

Eigen::MatrixXd motion(const Take& take) {
    Eigen::MatrixXd X(take.frame_count(), 3 * take.marker_count());
    for (int n = 0; n < take.frame_count(); ++n)
        for (int i = 0; i < take.marker_count(); ++i) X.block<1, 3>(n, 3 * i) = take.frames[static_cast<size_t>(n)].P.row(i);
    return X;
}

}  // namespace

bool EvalOptions::valid(std::string* why) const {
    if (holdout.empty()) {
        if (why) *why = "--holdout needs 'all' or a take name";
        return false;
    }
    return synth.valid(why);
}

EvalReport evaluate_synthesis(const UnitDatabase& corpus, const std::vector<Eigen::MatrixXd>& truth,
                              const EvalOptions& options, Progress* progress) {
    std::string why;
    if (!options.valid(&why)) throw UsageError(why);
    const int K = corpus.take_count();
    if (K < 2) throw Error("leave-one-out evaluation needs at least 2 takes, the corpus has " + std::to_string(K));
    MOFRAG_ASSERT(static_cast<int>(truth.size()) == K);
    std::vector<int> held;
    if (options.holdout == "all") {
        for (int k = 0; k < K; ++k) held.push_back(k);
    } else {
        const int k = corpus.take_index(options.holdout);
        if (k < 0) throw UsageError("no take named '" + options.holdout + "' in the corpus");
        held.push_back(k);
    }
    std::vector<int> lips = corpus.layout().indices_in(MarkerGroup::LipUpper);
    for (int i : corpus.layout().indices_in(MarkerGroup::LipLower)) lips.push_back(i);
    if (lips.empty())
        for (int i = 0; i < corpus.layout().size(); ++i) lips.push_back(i);
    const double rate = corpus.rate_hz();
    const int band = std::max(2, static_cast<int>(std::lround(0.25 * rate)));
    // The corpus's own distribution of frame-to-frame velocity change.
    std::vector<double> changes;
    for (const auto& t : corpus.takes())
        for (int n = 1; n + 1 < t.X.rows(); ++n) changes.push_back(velocity_change(t.X, n));
    std::sort(changes.begin(), changes.end());
    const double p95 = changes.empty() ? 1.0 : std::max(1e-9, changes[static_cast<size_t>(0.95 * (changes.size() - 1))]);

    Accumulator acc[4];
    acc[0].has_joins = acc[1].has_joins = true;
    EvalReport report;
    int done = 0;
    for (int h : held) {
        const auto& target_take = corpus.takes()[static_cast<size_t>(h)];
        const auto target_ids = corpus.take_phone_ids(h);
        std::vector<CorpusTake> rest;
        std::vector<const CorpusTake*> rest_ptr;
        for (int k = 0; k < K; ++k) {
            const auto ids = corpus.take_phone_ids(k);
            if (std::equal(ids.begin(), ids.end(), target_ids.begin(), target_ids.end())) continue;  // same sentence
            rest.push_back(corpus.takes()[static_cast<size_t>(k)]);
        }
        if (rest.empty()) {
            report.skipped.push_back(target_take.name + ": no other sentence to synthesise from");
            continue;
        }
        try {
            const auto db = UnitDatabase::build(corpus.layout(), rate, std::move(rest));
            for (const auto& t : db.takes()) rest_ptr.push_back(&t);
            tts::Utterance target;
            target.text = target_take.text;
            target.phones = target_take.phones;
            target.words = target_take.words;
            const Eigen::MatrixXd& T = truth[static_cast<size_t>(h)];
            const int F = static_cast<int>(T.rows());
            SynthOptions so = options.synth;
            so.rate_hz = rate;
            so.frame_count = F;
            SynthResult res[2];
            so.select = SelectMethod::Greedy;
            res[0] = synthesize(db, target, so);
            so.select = SelectMethod::Viterbi;
            res[1] = synthesize(db, target, so);
            const PhoneTargets targets(rest_ptr, rate);
            for (int m = 0; m < 2; ++m) {
                const Eigen::MatrixXd Y = motion(res[m].take);
                acc[m].add(Y, T, lips, band);
                for (size_t j = 0; j < res[m].join_times_s.size(); ++j) {
                    const double c = res[m].join_times_s[j], w = res[m].join_widths_s[j];
                    const int n0 = std::max(1, static_cast<int>(std::floor((c - 0.5 * w) * rate)));
                    const int n1 = std::min(F - 2, static_cast<int>(std::ceil((c + 0.5 * w) * rate)));
                    double worst = 0;
                    for (int n = n0; n <= n1; ++n) worst = std::max(worst, velocity_change(Y, n));
                    acc[m].jump_sum += worst / p95;
                    ++acc[m].joins;
                }
            }
            acc[2].add(targets.viseme(target_take.phones, F, rate), T, lips, band);
            acc[3].add(targets.dominance(target_take.phones, F, rate), T, lips, band);
            ++report.holdouts;
        } catch (const UsageError&) {
            throw;
        } catch (const Error& e) {
            report.skipped.push_back(target_take.name + ": " + e.what());
        }
        if (progress) progress->update(++done);
    }
    report.greedy = acc[0].score();
    report.viterbi = acc[1].score();
    report.viseme = acc[2].score();
    report.dominance = acc[3].score();
    return report;
}

std::string eval_report_json(const EvalReport& r) {
    auto m = [](const MethodScore& s) {
        nlohmann::ordered_json j{{"lve_rms_mm", s.lve_rms_mm}, {"lve_mean_mm", s.lve_mean_mm}, {"rmse_mm", s.rmse_mm},
                         {"dtw_mm", s.dtw_mm}};
        j["join_jump"] = s.join_jump ? nlohmann::ordered_json(*s.join_jump) : nlohmann::ordered_json(nullptr);
        return j;
    };
    nlohmann::ordered_json j{{"holdouts", r.holdouts},
                     {"methods", {{"greedy", m(r.greedy)}, {"viterbi", m(r.viterbi)}, {"viseme", m(r.viseme)},
                                  {"dominance", m(r.dominance)}}}};
    return j.dump();
}

}  // namespace mofrag::synth
