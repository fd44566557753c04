#pragma once
// Evaluation of the online cleaning chain under real head motion, shared by
// bench/live_headmotion.cpp (full size, JSON) and tests/clean/test_headmotion.cpp (the CI
// gate, smaller size).
//
// Synthetic cases: face motion in head space from the built-in speaking actor (sim/, known
// truth), carried by the head trajectory of the real facial take (its band's pose over time,
// also sped up), with seeded camera noise, occlusion bursts, dropped frames, label swaps and
// ghosts. The chain's head-space output is compared with the truth.
//
// Real take: the numbers that show how the chain holds on the real capture (rejected share,
// frames with every marker lost, band drift in head space, worst face-marker jump, and the
// distance from the offline `clean --stabilize` result).
#include <Eigen/Geometry>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include "clean/clean.h"
#include "clean/pipeline.h"
#include "clean/rigid_removal.h"
#include "core/rigid_alignment.h"
#include "core/take.h"
#include "sim/actor.h"
#include "sim/articulation.h"
#include "sim/face_rig.h"

namespace mofrag::headmotion {

using namespace mofrag::clean;

inline double percentile(std::vector<double> v, double q) {
    if (v.empty()) return 0;
    std::sort(v.begin(), v.end());
    const auto k = static_cast<size_t>(std::min<double>(static_cast<double>(v.size() - 1), q * static_cast<double>(v.size() - 1) + 0.5));
    return v[k];
}
inline double mean_of(const std::vector<double>& v) {
    double s = 0;
    for (double x : v) s += x;
    return v.empty() ? 0 : s / static_cast<double>(v.size());
}
inline bool has_estimate(SampleState s) { return s == SampleState::Measured || s == SampleState::Filled; }

/// Head poses (head → capture, mm) of a real take, one per frame, from the offline cleaner's
/// rigid fit of its band (RTS-smoothed, gap-filled: the smoothest estimate of the real
/// motion). Frames without a pose hold the previous one.
inline std::vector<Eigen::Isometry3d> real_head_trajectory(const Take& take, Eigen::Vector3d* band_centroid) {
    CleanOptions o;
    o.stabilize = true;
    const CleanResult r = clean::clean(take, o);
    std::vector<Eigen::Isometry3d> poses;
    Eigen::Isometry3d last = Eigen::Isometry3d::Identity();
    for (const RigidResult& f : r.report.stabilize.frames) {
        if (f.status == PoseStatus::Jig || f.status == PoseStatus::Degraded) last = f.pose;
        poses.push_back(last);
    }
    // Band centroid in head space (where the real face is).
    Eigen::Vector3d c = Eigen::Vector3d::Zero();
    int n = 0;
    for (const std::string& name : r.report.jig) {
        const int row = *take.layout.index_of(name);
        for (const MarkerFrame& f : r.take.frames)
            if (f.valid(row)) {
                c += f.P.row(row).transpose();
                ++n;
            }
    }
    if (band_centroid) *band_centroid = n > 0 ? Eigen::Vector3d(c / n) : Eigen::Vector3d::Zero();
    return poses;
}

/// Pose at fractional frame u (linear translation, slerp rotation; clamped to the ends).
inline Eigen::Isometry3d pose_at(const std::vector<Eigen::Isometry3d>& poses, double u) {
    const double last = static_cast<double>(poses.size() - 1);
    u = std::clamp(u, 0.0, last);
    const auto a = static_cast<size_t>(std::floor(u));
    const size_t b = std::min(a + 1, poses.size() - 1);
    const double w = u - static_cast<double>(a);
    const Eigen::Quaterniond qa(poses[a].linear()), qb(poses[b].linear());
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = qa.slerp(w, qb).toRotationMatrix();
    T.translation() = (1 - w) * poses[a].translation() + w * poses[b].translation();
    return T;
}

/// Faults injected into a synthetic case.
struct Faults {
    bool occlusion = false;  ///< occlusion bursts: groups of neighbouring markers, 3–30 frames
    bool dropped = false;    ///< whole frames that never arrive (the next one has twice the step)
    bool swaps = false;      ///< two neighbouring labels exchange places for 2–8 frames
    bool ghosts = false;     ///< a label jumps onto a point beside another marker for 1–5 frames
    std::string name() const {
        if (occlusion && dropped && swaps && ghosts) return "all";
        std::string s;
        if (occlusion) s += "occlusion";
        if (dropped) s += (s.empty() ? "" : "+") + std::string("dropped");
        if (swaps) s += (s.empty() ? "" : "+") + std::string("swaps");
        if (ghosts) s += (s.empty() ? "" : "+") + std::string("ghosts");
        return s.empty() ? "noise" : s;
    }
};

/// One synthetic case.
struct CaseSpec {
    double speed = 1;        ///< head trajectory time scale (2 = the real motion twice as fast)
    Faults faults;
    double noise_mm = 0.2;   ///< per-axis Gaussian camera noise, mm
    int frames = 2000;       ///< length, frames at 100 Hz
    std::uint64_t seed = 1;
};

/// What a case measured.
struct CaseResult {
    std::string faults;
    double speed = 1;
    std::int64_t face_samples = 0;           ///< face samples compared (output measured)
    double face_mean_mm = 0, face_p99_mm = 0, face_max_mm = 0;  ///< head-space face error
    double predicted_p99_mm = 0;             ///< error of gap predictions (no goal), mm
    std::int64_t good_samples = 0;           ///< input samples with no fault
    std::int64_t good_rejected = 0;          ///< of those, refused by the chain
    std::int64_t faulty_samples = 0;         ///< swapped / ghost samples injected
    std::int64_t faulty_passed = 0;          ///< of those, output as measurements
    std::int64_t swaps_counted = 0, ghosts_counted = 0, band_outliers_counted = 0;
    int latency_frames = 0;                  ///< shift of the output against the truth that fits best
    double chain_us_per_frame = 0;           ///< mean process() time, µs
    int markers = 0;
};

/// Synthetic speech-like face motion (66 face + 7 jig markers, head space, mm) at 100 Hz:
/// the built-in actor speaking a seeded phone sequence (no Festival needed).
inline Take actor_face_motion(int frames, std::uint64_t seed) {
    static const sim::FaceRig rig = sim::procedural_rig();
    std::mt19937_64 rng(seed);
    const std::vector<sim::PhoneTarget> table = sim::phone_table();
    std::uniform_int_distribution<size_t> pick(0, table.size() - 1);
    std::uniform_real_distribution<double> dur(0.06, 0.18);
    std::vector<PhoneSegment> phones;
    double t = 0;
    const double end = frames / 100.0 + 0.2;
    while (t < end) {
        PhoneSegment p;
        p.label = table[pick(rng)].phone;
        p.start_s = t;
        t += dur(rng);
        p.end_s = t;
        phones.push_back(p);
    }
    sim::ActorOptions ao;
    ao.rate_hz = 100;
    ao.head.rotation_deg = 0;
    ao.head.translation_mm = 0;
    ao.capture.noise_mm = 0;
    ao.capture.spike_rate = 0;
    ao.capture.swap_rate = 0;
    ao.capture.gap_rate_hz = 0;
    sim::SimTake st = sim::perform(rig, "synthetic speech", phones, {}, Audio{}, sim::sample_style(seed), ao);
    st.truth.frames.resize(static_cast<size_t>(std::min<std::int64_t>(frames, st.truth.frame_count())));
    return st.truth;
}

/// Runs one synthetic case through the chain (`options`: the pipeline settings under test).
inline CaseResult run_case(const CaseSpec& spec, const std::vector<Eigen::Isometry3d>& real_poses,
                           const Eigen::Vector3d& band_centroid, const clean::PipelineOptions& options) {
    using namespace mofrag::clean;
    const Take truth = actor_face_motion(spec.frames, spec.seed);
    const int M = truth.marker_count();
    const int T = static_cast<int>(truth.frames.size());
    std::vector<int> jig = truth.layout.indices_in(MarkerGroup::Jig);
    std::vector<char> is_jig(static_cast<size_t>(M), 0);
    for (int r : jig) is_jig[static_cast<size_t>(r)] = 1;
    // Put the actor's face where the real one was: its jig centroid on the real band's.
    Eigen::Vector3d sim_c = Eigen::Vector3d::Zero();
    for (int r : jig) sim_c += truth.frames[0].P.row(r).transpose();
    sim_c /= static_cast<double>(std::max<size_t>(1, jig.size()));
    Eigen::Isometry3d A = Eigen::Isometry3d::Identity();
    A.translation() = band_centroid - sim_c;

    std::mt19937_64 rng(spec.seed * 7919 + 17);
    std::normal_distribution<double> gauss(0, 1);
    std::uniform_real_distribution<double> u01(0, 1);
    // Neighbours in head space (for swaps, ghosts and occlusion groups).
    const Positions& rest = truth.frames[0].P;
    auto neighbours = [&](int i, int count, bool band) {
        std::vector<std::pair<double, int>> d;
        for (int j = 0; j < M; ++j)
            if (j != i && (is_jig[static_cast<size_t>(j)] != 0) == band) d.emplace_back((rest.row(j) - rest.row(i)).norm(), j);
        std::sort(d.begin(), d.end());
        std::vector<int> out;
        for (int k = 0; k < count && k < static_cast<int>(d.size()); ++k) out.push_back(d[static_cast<size_t>(k)].second);
        return out;
    };

    Take in;
    in.layout = truth.layout;
    in.rate_hz = 100;
    std::vector<std::vector<char>> fault(static_cast<size_t>(T), std::vector<char>(static_cast<size_t>(M), 0));
    std::vector<Eigen::Isometry3d> pose(static_cast<size_t>(T));
    for (int t = 0; t < T; ++t) {
        pose[static_cast<size_t>(t)] = pose_at(real_poses, t * spec.speed) * A;
        MarkerFrame f(M);
        for (int i = 0; i < M; ++i) {
            const Eigen::Vector3d c = pose[static_cast<size_t>(t)] * Eigen::Vector3d(truth.frames[static_cast<size_t>(t)].P.row(i).transpose());
            f.P.row(i) = (c + spec.noise_mm * Eigen::Vector3d(gauss(rng), gauss(rng), gauss(rng))).transpose();
            f.state[static_cast<size_t>(i)] = SampleState::Measured;
        }
        f.index = t;
        f.source_time_s = t / 100.0;
        in.frames.push_back(std::move(f));
    }
    auto true_capture = [&](int t, int i) {
        return Eigen::Vector3d(pose[static_cast<size_t>(t)] * Eigen::Vector3d(truth.frames[static_cast<size_t>(t)].P.row(i).transpose()));
    };
    const int warm = 30;  // start-up: the reference frame and the first filter steps
    std::uniform_int_distribution<int> any_face(0, M - 1);
    auto random_face = [&] {
        int i;
        do i = any_face(rng);
        while (is_jig[static_cast<size_t>(i)]);
        return i;
    };
    auto random_band = [&] { return jig[static_cast<size_t>(std::uniform_int_distribution<size_t>(0, jig.size() - 1)(rng))]; };
    const double seconds = T / 100.0;
    if (spec.faults.occlusion) {
        // About one burst a second: a face marker and 2–8 neighbours, or 1–2 band markers.
        for (int b = 0; b < static_cast<int>(seconds); ++b) {
            const int t0 = warm + static_cast<int>(u01(rng) * (T - warm - 30));
            const int len = 3 + static_cast<int>(u01(rng) * 28);
            std::vector<int> rows;
            if (u01(rng) < 0.25) {
                const int a = random_band();
                rows.push_back(a);
                if (u01(rng) < 0.5) rows.push_back(neighbours(a, 1, true)[0]);
            } else {
                const int a = random_face();
                rows = neighbours(a, 2 + static_cast<int>(u01(rng) * 7), false);
                rows.push_back(a);
            }
            for (int t = t0; t < std::min(T, t0 + len); ++t)
                for (int r : rows) in.frames[static_cast<size_t>(t)].state[static_cast<size_t>(r)] = SampleState::Occluded;
        }
    }
    if (spec.faults.swaps) {
        // About 0.5 a second: two neighbouring face markers (or two band markers) exchange labels.
        for (int b = 0; b < static_cast<int>(seconds * 0.5); ++b) {
            const bool band = u01(rng) < 0.25;
            const int a = band ? random_band() : random_face();
            const int o = neighbours(a, 1, band)[0];
            const int t0 = warm + static_cast<int>(u01(rng) * (T - warm - 10));
            const int len = 2 + static_cast<int>(u01(rng) * 7);
            for (int t = t0; t < std::min(T, t0 + len); ++t) {
                MarkerFrame& f = in.frames[static_cast<size_t>(t)];
                if (!has_estimate(f.state[static_cast<size_t>(a)]) || !has_estimate(f.state[static_cast<size_t>(o)])) continue;
                if (fault[static_cast<size_t>(t)][static_cast<size_t>(a)] || fault[static_cast<size_t>(t)][static_cast<size_t>(o)]) continue;
                const Eigen::RowVector3d pa = f.P.row(a);
                f.P.row(a) = f.P.row(o);
                f.P.row(o) = pa;
                fault[static_cast<size_t>(t)][static_cast<size_t>(a)] = fault[static_cast<size_t>(t)][static_cast<size_t>(o)] = 1;
            }
        }
    }
    if (spec.faults.ghosts) {
        // About 0.5 a second: a label jumps onto a point within 1 mm of a neighbouring marker.
        for (int b = 0; b < static_cast<int>(seconds * 0.5); ++b) {
            const bool band = u01(rng) < 0.25;
            const int a = band ? random_band() : random_face();
            const int o = neighbours(a, 3, band)[static_cast<size_t>(u01(rng) * 2.999)];
            const int t0 = warm + static_cast<int>(u01(rng) * (T - warm - 10));
            const int len = 1 + static_cast<int>(u01(rng) * 5);
            const Eigen::Vector3d off = Eigen::Vector3d(gauss(rng), gauss(rng), gauss(rng)).normalized() * u01(rng);
            for (int t = t0; t < std::min(T, t0 + len); ++t) {
                MarkerFrame& f = in.frames[static_cast<size_t>(t)];
                if (!has_estimate(f.state[static_cast<size_t>(a)]) || fault[static_cast<size_t>(t)][static_cast<size_t>(a)]) continue;
                f.P.row(a) = (true_capture(t, o) + off).transpose();
                fault[static_cast<size_t>(t)][static_cast<size_t>(a)] = 1;
            }
        }
    }
    std::vector<char> dropped(static_cast<size_t>(T), 0);
    if (spec.faults.dropped) {
        // About 2 % of the frames never arrive, never two in a row.
        for (int t = warm; t < T - 1; ++t)
            if (u01(rng) < 0.02 && !dropped[static_cast<size_t>(t - 1)]) dropped[static_cast<size_t>(t)] = 1;
    }

    Pipeline p(in.layout, options);
    CaseResult res;
    res.faults = spec.faults.name();
    res.speed = spec.speed;
    res.markers = M;
    // Output per frame, head space (the frames that arrived).
    std::vector<Positions> out(static_cast<size_t>(T));
    std::vector<std::vector<SampleState>> out_state(static_cast<size_t>(T));
    double time_sum = 0;
    std::int64_t processed = 0;
    for (int t = 0; t < T; ++t) {
        if (dropped[static_cast<size_t>(t)]) continue;
        const auto c0 = std::chrono::steady_clock::now();
        const PipelineFrame& f = p.process(in.frames[static_cast<size_t>(t)]);
        time_sum += std::chrono::duration<double>(std::chrono::steady_clock::now() - c0).count();
        ++processed;
        out[static_cast<size_t>(t)] = f.stabilized.P;
        out_state[static_cast<size_t>(t)] = f.stabilized.state;
        for (int i = 0; i < M; ++i) {
            const SampleState si = in.frames[static_cast<size_t>(t)].state[static_cast<size_t>(i)];
            if (!has_estimate(si)) continue;
            const bool passed = has_estimate(f.stabilized.state[static_cast<size_t>(i)]);
            if (fault[static_cast<size_t>(t)][static_cast<size_t>(i)]) {
                ++res.faulty_samples;
                res.faulty_passed += passed;
            } else if (t >= warm) {
                ++res.good_samples;
                res.good_rejected += !passed;
            }
        }
        if (t == T - 1 || (t == T - 2 && dropped[static_cast<size_t>(T - 1)])) {
            res.ghosts_counted = f.ghosts_total;
            res.swaps_counted = f.swaps_total;
            res.band_outliers_counted = f.band_outliers_total;
        }
    }
    res.chain_us_per_frame = processed > 0 ? time_sum / static_cast<double>(processed) * 1e6 : 0;

    // Head space is defined up to one rigid transform (the reference frame): fit it once, over
    // every measured output sample of the take, then measure the face.
    std::vector<Eigen::Vector3d> from, to;
    for (int t = warm; t < T; ++t) {
        if (out_state[static_cast<size_t>(t)].empty()) continue;
        for (int i = 0; i < M; i += 1)
            if (out_state[static_cast<size_t>(t)][static_cast<size_t>(i)] == SampleState::Measured &&
                !fault[static_cast<size_t>(t)][static_cast<size_t>(i)]) {
                from.emplace_back(out[static_cast<size_t>(t)].row(i).transpose());
                to.emplace_back(truth.frames[static_cast<size_t>(t)].P.row(i).transpose());
            }
    }
    Eigen::Matrix3Xd a(3, static_cast<Eigen::Index>(from.size())), b(3, static_cast<Eigen::Index>(to.size()));
    for (size_t k = 0; k < from.size(); ++k) {
        a.col(static_cast<Eigen::Index>(k)) = from[k];
        b.col(static_cast<Eigen::Index>(k)) = to[k];
    }
    const Eigen::Isometry3d G = rigid_alignment(a, b, nullptr).value_or(Eigen::Isometry3d::Identity());
    auto errors = [&](int shift, SampleState want, std::vector<double>* e) {
        e->clear();
        for (int t = warm + 5; t < T; ++t) {
            if (out_state[static_cast<size_t>(t)].empty()) continue;
            for (int i = 0; i < M; ++i) {
                if (is_jig[static_cast<size_t>(i)]) continue;
                if (out_state[static_cast<size_t>(t)][static_cast<size_t>(i)] != want) continue;
                const Eigen::Vector3d h = G * Eigen::Vector3d(out[static_cast<size_t>(t)].row(i).transpose());
                e->push_back((h - Eigen::Vector3d(truth.frames[static_cast<size_t>(t - shift)].P.row(i).transpose())).norm());
            }
        }
    };
    std::vector<double> e;
    double best = 1e30;
    for (int s = 0; s <= 3; ++s) {
        errors(s, SampleState::Measured, &e);
        double ss = 0;
        for (double x : e) ss += x * x;
        if (ss < best) {
            best = ss;
            res.latency_frames = s;
        }
    }
    errors(0, SampleState::Measured, &e);
    res.face_samples = static_cast<std::int64_t>(e.size());
    res.face_mean_mm = mean_of(e);
    res.face_p99_mm = percentile(e, 0.99);
    res.face_max_mm = e.empty() ? 0 : *std::max_element(e.begin(), e.end());
    errors(0, SampleState::Predicted, &e);
    res.predicted_p99_mm = percentile(e, 0.99);
    return res;
}

/// What the chain does on the real take.
struct RealTakeResult {
    std::int64_t frames = 0;
    std::int64_t valid_samples = 0;       ///< measured input samples
    std::int64_t rejected = 0;            ///< of those, not passed as measurements (rejected)
    std::int64_t frames_all_lost = 0;     ///< frames with input but no measured output sample
    double band_p99_mm = 0, band_max_mm = 0;      ///< band markers' distance from their mean head-space position
    double band4_p99_mm = 0, band4_max_mm = 0;    ///< the same for root-1..4
    double face_jump_max_mm = 0;          ///< largest second difference of a face marker (head space)
    double live_offline_p99_mm = 0;       ///< |live − offline| head-space face, both measured
    double live_offline_aligned_p99_mm = 0;  ///< the same after one rigid alignment of the two head spaces
    double live_offline_max_mm = 0;
    double offline_band_max_mm = 0, offline_band4_max_mm = 0;  ///< `clean --stabilize`, same measure
    double offline_face_jump_max_mm = 0;  ///< `clean --stabilize`, same measure
    double chain_us_per_frame = 0;
};

/// Replays `take` through the chain frame by frame as the live path does (`options` with
/// default_dt_s = 1 / rate) and compares with `clean --stabilize`.
inline RealTakeResult real_take(const Take& take, clean::PipelineOptions options) {
    using namespace mofrag::clean;
    RealTakeResult r;
    if (take.rate_hz > 0) options.kalman.default_dt_s = 1.0 / take.rate_hz;
    const int M = take.marker_count();
    const int T = static_cast<int>(take.frames.size());
    Pipeline p(take.layout, options);
    std::vector<Positions> out(static_cast<size_t>(T));
    std::vector<std::vector<SampleState>> st(static_cast<size_t>(T));
    double time_sum = 0;
    for (int t = 0; t < T; ++t) {
        const MarkerFrame& in = take.frames[static_cast<size_t>(t)];
        const auto c0 = std::chrono::steady_clock::now();
        const PipelineFrame& f = p.process(in);
        time_sum += std::chrono::duration<double>(std::chrono::steady_clock::now() - c0).count();
        out[static_cast<size_t>(t)] = f.stabilized.P;
        st[static_cast<size_t>(t)] = f.stabilized.state;
        int in_valid = 0, out_valid = 0;
        for (int i = 0; i < M; ++i) {
            if (!(in.valid(i) && in.P.row(i).allFinite())) continue;
            ++in_valid;
            ++r.valid_samples;
            if (has_estimate(f.stabilized.state[static_cast<size_t>(i)])) ++out_valid;
            else ++r.rejected;
        }
        if (in_valid > 0 && out_valid == 0) ++r.frames_all_lost;
    }
    r.frames = T;
    r.chain_us_per_frame = T > 0 ? time_sum / T * 1e6 : 0;
    const std::vector<int> band = p.jig_rows();
    std::vector<char> is_band(static_cast<size_t>(M), 0);
    for (int b : band) is_band[static_cast<size_t>(b)] = 1;
    // Band drift: distance from each band marker's mean head-space position (after the first
    // 200 frames, when the stable face markers have joined the fit).
    const int start = std::min(T, 200);
    std::vector<double> all, four;
    for (int b : band) {
        Eigen::Vector3d mean = Eigen::Vector3d::Zero();
        int n = 0;
        for (int t = start; t < T; ++t)
            if (has_estimate(st[static_cast<size_t>(t)][static_cast<size_t>(b)])) {
                mean += out[static_cast<size_t>(t)].row(b).transpose();
                ++n;
            }
        if (n == 0) continue;
        mean /= n;
        const std::string& name = take.layout[b].name;
        const bool first4 = name.size() >= 6 && name.compare(name.size() - 2, 1, "-") == 0 && name.back() >= '1' && name.back() <= '4';
        for (int t = start; t < T; ++t)
            if (has_estimate(st[static_cast<size_t>(t)][static_cast<size_t>(b)])) {
                const double d = (Eigen::Vector3d(out[static_cast<size_t>(t)].row(b).transpose()) - mean).norm();
                all.push_back(d);
                if (first4) four.push_back(d);
            }
    }
    r.band_p99_mm = percentile(all, 0.99);
    r.band_max_mm = all.empty() ? 0 : *std::max_element(all.begin(), all.end());
    r.band4_p99_mm = percentile(four, 0.99);
    r.band4_max_mm = four.empty() ? 0 : *std::max_element(four.begin(), four.end());
    // Worst jump: second difference of the positions the chain outputs (anything but occluded).
    for (int i = 0; i < M; ++i) {
        if (is_band[static_cast<size_t>(i)]) continue;
        for (int t = start + 1; t + 1 < T; ++t) {
            auto ok = [&](int k) { return st[static_cast<size_t>(k)][static_cast<size_t>(i)] != SampleState::Occluded; };
            if (!ok(t - 1) || !ok(t) || !ok(t + 1)) continue;
            const double j = (out[static_cast<size_t>(t + 1)].row(i) - 2 * out[static_cast<size_t>(t)].row(i) + out[static_cast<size_t>(t - 1)].row(i)).norm();
            r.face_jump_max_mm = std::max(r.face_jump_max_mm, j);
        }
    }
    // Offline: clean --stabilize (RTS, fill, stabilise). Where both measured.
    CleanOptions co;
    co.stabilize = true;
    const CleanResult off = clean::clean(take, co);
    std::vector<Eigen::Vector3d> a, b;
    for (int t = start; t < T; ++t)
        for (int i = 0; i < M; ++i) {
            if (is_band[static_cast<size_t>(i)]) continue;
            if (st[static_cast<size_t>(t)][static_cast<size_t>(i)] != SampleState::Measured) continue;
            if (off.take.frames[static_cast<size_t>(t)].state[static_cast<size_t>(i)] != SampleState::Measured) continue;
            a.emplace_back(out[static_cast<size_t>(t)].row(i).transpose());
            b.emplace_back(off.take.frames[static_cast<size_t>(t)].P.row(i).transpose());
        }
    std::vector<double> d;
    for (size_t k = 0; k < a.size(); ++k) d.push_back((a[k] - b[k]).norm());
    r.live_offline_p99_mm = percentile(d, 0.99);
    r.live_offline_max_mm = d.empty() ? 0 : *std::max_element(d.begin(), d.end());
    Eigen::Matrix3Xd A(3, static_cast<Eigen::Index>(a.size())), B(3, static_cast<Eigen::Index>(b.size()));
    for (size_t k = 0; k < a.size(); ++k) {
        A.col(static_cast<Eigen::Index>(k)) = a[k];
        B.col(static_cast<Eigen::Index>(k)) = b[k];
    }
    const Eigen::Isometry3d G = rigid_alignment(A, B, nullptr).value_or(Eigen::Isometry3d::Identity());
    for (size_t k = 0; k < a.size(); ++k) d[k] = (G * a[k] - b[k]).norm();
    r.live_offline_aligned_p99_mm = percentile(d, 0.99);
    // The offline result measured the same way (band drift, worst jump).
    std::vector<double> off_all, off_four;
    for (int bnd : band) {
        Eigen::Vector3d mean = Eigen::Vector3d::Zero();
        int n = 0;
        for (int t = start; t < T; ++t)
            if (off.take.frames[static_cast<size_t>(t)].valid(bnd)) {
                mean += off.take.frames[static_cast<size_t>(t)].P.row(bnd).transpose();
                ++n;
            }
        if (n == 0) continue;
        mean /= n;
        const std::string& name = take.layout[bnd].name;
        const bool first4 = name.size() >= 6 && name.compare(name.size() - 2, 1, "-") == 0 && name.back() >= '1' && name.back() <= '4';
        for (int t = start; t < T; ++t)
            if (off.take.frames[static_cast<size_t>(t)].valid(bnd)) {
                const double dd = (Eigen::Vector3d(off.take.frames[static_cast<size_t>(t)].P.row(bnd).transpose()) - mean).norm();
                off_all.push_back(dd);
                if (first4) off_four.push_back(dd);
            }
    }
    r.offline_band_max_mm = off_all.empty() ? 0 : *std::max_element(off_all.begin(), off_all.end());
    r.offline_band4_max_mm = off_four.empty() ? 0 : *std::max_element(off_four.begin(), off_four.end());
    for (int i = 0; i < M; ++i) {
        if (is_band[static_cast<size_t>(i)]) continue;
        for (int t = start + 1; t + 1 < T; ++t) {
            auto ok = [&](int k) { return off.take.frames[static_cast<size_t>(k)].valid(i); };
            if (!ok(t - 1) || !ok(t) || !ok(t + 1)) continue;
            const auto& F = off.take.frames;
            const double j = (F[static_cast<size_t>(t + 1)].P.row(i) - 2 * F[static_cast<size_t>(t)].P.row(i) + F[static_cast<size_t>(t - 1)].P.row(i)).norm();
            r.offline_face_jump_max_mm = std::max(r.offline_face_jump_max_mm, j);
        }
    }
    return r;
}

}  // namespace mofrag::headmotion
