#include "clean/clean.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>

#include "clean/noise_estimate.h"
#include "core/error.h"

namespace mofrag::clean {

const char* filter_mode_name(FilterMode m) {
    switch (m) {
        case FilterMode::None: return "none";
        case FilterMode::Kalman: return "kalman";
        case FilterMode::Rts: return "rts";
    }
    return "none";
}

std::optional<FilterMode> filter_mode_from_name(const std::string& name) {
    for (auto m : {FilterMode::None, FilterMode::Kalman, FilterMode::Rts})
        if (name == filter_mode_name(m)) return m;
    return std::nullopt;
}

KalmanOptions rts_kalman_defaults() {
    KalmanOptions k;
    k.model = MotionModel::ConstantAcceleration;
    k.process_noise = 3.0e5;
    return k;
}

void set_filter_defaults(CleanOptions& options, FilterMode mode) {
    options.filter = mode;
    if (mode == FilterMode::Kalman) {
        options.kalman = KalmanOptions{};
        options.jig_process_noise = 200;
    } else {
        options.kalman = rts_kalman_defaults();
        options.jig_process_noise = 2.0e3;
    }
}

bool CleanOptions::valid(std::string* why) const {
    if (filter != FilterMode::None && !kalman.valid(why)) return false;
    if (!fill.valid(why)) return false;
    if (stabilize && !rigid.valid(why)) return false;
    if (!(jig_process_noise >= 0)) {
        if (why) *why = "clean: jig_process_noise must be >= 0";
        return false;
    }
    if (estimate_noise && (!(noise_floor_mm > 0) || !std::isfinite(noise_floor_mm))) {
        if (why) *why = "clean: noise_floor_mm must be > 0";
        return false;
    }
    if (auto_stable_count < 0) {
        if (why) *why = "clean: auto_stable_count must be >= 0";
        return false;
    }
    return true;
}

std::vector<std::string> apply_layout(Take& take, const MarkerLayout& layout) {
    std::vector<std::string> missing;
    for (int i = 0; i < layout.size(); ++i) {
        const auto row = take.layout.index_of(layout[i].name);
        if (!row) {
            missing.push_back(layout[i].name);
            continue;
        }
        take.layout[*row].group = layout[i].group;
        take.layout[*row].vertex = layout[i].vertex;
    }
    return missing;
}

std::vector<int> resolve_jig_rows(const Take& take, const std::vector<std::string>& names, std::string* source) {
    std::vector<int> rows;
    if (!names.empty()) {
        std::vector<std::string> missing;
        for (const auto& n : names) {
            if (auto r = take.layout.index_of(n)) rows.push_back(*r);
            else missing.push_back(n);
        }
        if (!missing.empty()) {
            std::string list;
            for (const auto& m : missing) list += (list.empty() ? "" : ", ") + m;
            throw UsageError("--jig names " + std::to_string(missing.size()) + " marker(s) the take lacks: " + list);
        }
        if (source) *source = "option";
        return rows;
    }
    rows = take.layout.indices_in(MarkerGroup::Jig);
    if (!rows.empty()) {
        if (source) *source = "layout";
        return rows;
    }
    rows = jig_rows_by_name(take.layout);
    if (rows.size() >= 3) {
        if (source) *source = "names";
        return rows;
    }
    rows = rigid_set_by_distance(take);
    if (source) *source = rows.empty() ? "" : "rigidity";
    return rows;
}

namespace {

std::vector<std::string> names_of(const Take& t, const std::vector<int>& rows) {
    std::vector<std::string> out;
    for (int r : rows) out.push_back(t.layout[r].name);
    return out;
}

}  // namespace

CleanResult clean(const Take& input, const CleanOptions& options, Progress* progress) {
    std::string why;
    if (!options.valid(&why)) throw UsageError(why);
    CleanResult res;
    res.take = input;
    Take& take = res.take;
    CleanReport& rep = res.report;
    const int M = take.marker_count();
    rep.frames = take.frame_count();
    rep.markers = M;
    rep.rate_hz = take.rate_hz;
    rep.filter = filter_mode_name(options.filter);
    rep.fill = fill_method_name(options.fill.method);
    if (take.frames.empty()) throw Error("clean: the take has no frames");
    if (M == 0) throw Error("clean: the take has no markers");
    rep.per_marker.resize(static_cast<size_t>(M));
    for (int i = 0; i < M; ++i) rep.per_marker[static_cast<size_t>(i)].name = take.layout[i].name;

    // NaN / inf coordinates are occlusion, never data.
    std::int64_t valid_samples = 0;
    for (auto& f : take.frames) {
        if (f.size() != M) throw Error("clean: frame " + std::to_string(f.index) + " has " + std::to_string(f.size()) +
                                       " markers, the layout " + std::to_string(M));
        for (int i = 0; i < M; ++i) {
            if (!has_position(f.state[static_cast<size_t>(i)])) continue;
            auto& st = rep.per_marker[static_cast<size_t>(i)];
            if (!f.P.row(i).allFinite()) {
                f.state[static_cast<size_t>(i)] = SampleState::Occluded;
                ++st.nan_samples;
                ++rep.nan_samples;
                continue;
            }
            ++st.measured;
            ++valid_samples;
        }
    }
    if (rep.nan_samples > 0)
        rep.warnings.push_back(std::to_string(rep.nan_samples) + " sample(s) with NaN / infinite coordinates treated as occluded");
    if (valid_samples == 0) throw Error("clean: the take has no valid sample (every marker occluded in all " +
                                        std::to_string(take.frames.size()) + " frames)");
    if (take.rate_hz <= 0) {
        rep.warnings.push_back("take has no frame rate; assuming 100 Hz");
        take.rate_hz = 100;
    }

    // Markers the caller excludes from filling.
    std::vector<int> excluded;
    {
        std::string missing;
        for (const auto& n : options.exclude_names) {
            if (auto r = take.layout.index_of(n)) excluded.push_back(*r);
            else missing += (missing.empty() ? "" : ", ") + n;
        }
        if (!missing.empty()) throw UsageError("--exclude names marker(s) the take lacks: " + missing);
    }

    // Jig rows: needed by stabilisation and (as head frame) by the PCA fill.
    std::vector<int> jig = options.rigid.jig;
    std::string jig_source = jig.empty() ? "" : "option";
    if (jig.empty()) jig = resolve_jig_rows(take, options.jig_names, &jig_source);
    const size_t jig_found = jig.size();
    if (jig.size() < 3) {
        jig.clear();
        jig_source.clear();
    }
    rep.jig = names_of(take, jig);
    rep.jig_source = jig_source;
    if (progress) progress->update(1);

    // Head space first (with --stabilize): the pose of every frame from the band as it was
    // measured (its consistency gate refuses band samples that disagree with the others), so
    // the gate, the smoother and the fill then run where only the face moves, as the online
    // chain does. A band smoothed marker by marker before the fit would carry the smoother's
    // errors on fast head motion into head space.
    KalmanOptions kalman = options.kalman;
    if (options.stabilize) {
        if (jig.size() < 3)
            throw UsageError("clean: --stabilize needs at least 3 jig markers, found " + std::to_string(jig_found) +
                             " (use --jig NAMES or a layout with group \"jig\")");
        RigidOptions ro = options.rigid;
        ro.jig = jig;
        if (ro.stable.empty()) {
            for (auto g : {MarkerGroup::Forehead, MarkerGroup::Nose})
                for (int r : take.layout.indices_in(g))
                    if (std::find(jig.begin(), jig.end(), r) == jig.end()) ro.stable.push_back(r);
            if (ro.stable.empty() && options.auto_stable_count > 0 && static_cast<int>(jig.size()) < kJigAlone)
                ro.stable = least_moving_rows(take, jig, options.auto_stable_count);
        }
        if (ro.gate_sigmas == 0 && options.filter != FilterMode::None && options.kalman.gate_sigmas > 0) {
            ro.gate_sigmas = options.kalman.gate_sigmas;
            ro.gate_floor_mm = options.kalman.measurement_sigma_mm;
        }
        rep.stable = names_of(take, ro.stable);
        rep.stabilize = stabilize_take(take, ro);
        rep.stabilized = true;
        if (options.estimate_noise) {
            if (const std::optional<double> s = measurement_sigma_estimate(take)) {
                // The measured noise sets the gain; the gate keeps the width it was set for.
                if (kalman.gate_noise_floor_mm == 0) kalman.gate_noise_floor_mm = kalman.measurement_sigma_mm;
                kalman.measurement_sigma_mm = std::max(options.noise_floor_mm, *s);
            }
        }
    }
    rep.measurement_sigma_mm = kalman.measurement_sigma_mm;

    // 1–2. Gate + filter.
    if (options.filter != FilterMode::None) {
        const bool rts = options.filter == FilterMode::Rts;
        std::vector<int> face;
        for (int i = 0; i < M; ++i)
            if (std::find(jig.begin(), jig.end(), i) == jig.end()) face.push_back(i);
        OfflineFilterStats st;
        if (options.jig_process_noise > 0 && !jig.empty()) {
            KalmanOptions jo = kalman;
            jo.process_noise = options.jig_process_noise;
            const OfflineFilterStats sj = filter_take(take, jo, rts, jig);
            st = face.empty() ? OfflineFilterStats{std::vector<std::int64_t>(static_cast<size_t>(M), 0)}
                              : filter_take(take, kalman, rts, face);
            for (int r : jig) st.rejected[static_cast<size_t>(r)] = sj.rejected[static_cast<size_t>(r)];
        } else {
            st = filter_take(take, kalman, rts);
        }
        for (int i = 0; i < M; ++i) {
            rep.per_marker[static_cast<size_t>(i)].rejected = st.rejected[static_cast<size_t>(i)];
            rep.rejected += st.rejected[static_cast<size_t>(i)];
        }
    }
    if (progress) progress->update(2);

    // 3. Gaps.
    GapFillOptions fo = options.fill;
    if (fo.rigid_rows.empty()) fo.rigid_rows = jig;
    for (int r : excluded)
        if (std::find(fo.exclude_rows.begin(), fo.exclude_rows.end(), r) == fo.exclude_rows.end())
            fo.exclude_rows.push_back(r);
    const GapFillReport gr = fill_gaps(take, fo);
    const int T = static_cast<int>(take.frames.size());
    for (int i = 0; i < M; ++i) {
        const MarkerFillStats& fs = gr.markers[static_cast<size_t>(i)];
        rep.per_marker[static_cast<size_t>(i)].fill = fs;
        if (fs.skipped == FillSkip::None) continue;
        rep.not_filled.push_back(take.layout[i].name);
        if (fs.skipped == FillSkip::LowCoverage && fs.gaps_found > 0 && options.fill.method != FillMethod::None) {
            char pct[64];
            std::snprintf(pct, sizeof pct, "%.1f %%, below the minimum coverage of %.0f %%", 100 * fs.coverage,
                          100 * fo.min_coverage);
            rep.warnings.push_back(take.layout[i].name + ": has a position in " +
                                   std::to_string(T - fs.samples_missing) + " of " + std::to_string(T) +
                                   " frames (" + pct + "): its " + std::to_string(fs.gaps_found) +
                                   " gap(s) are not filled");
        }
    }
    rep.min_coverage = fo.min_coverage;
    rep.gaps_found = gr.gaps_found;
    rep.gaps_filled = gr.gaps_filled;
    rep.samples_filled = gr.samples_filled;
    if (progress) progress->update(3);

    // 4. How still the jig is in head space.
    if (options.stabilize) {
        // How still the jig is in head space.
        double ss = 0;
        std::int64_t n = 0;
        for (int r : jig) {
            Eigen::RowVector3d mean = Eigen::RowVector3d::Zero();
            int c = 0;
            for (size_t t = 0; t < take.frames.size(); ++t) {
                const auto& f = take.frames[t];
                const auto s = rep.stabilize.frames[t].status;
                if (!f.valid(r) || (s != PoseStatus::Jig && s != PoseStatus::Degraded)) continue;
                mean += f.P.row(r);
                ++c;
            }
            if (c == 0) continue;
            mean /= c;
            for (size_t t = 0; t < take.frames.size(); ++t) {
                const auto& f = take.frames[t];
                const auto s = rep.stabilize.frames[t].status;
                if (!f.valid(r) || (s != PoseStatus::Jig && s != PoseStatus::Degraded)) continue;
                ss += (f.P.row(r) - mean).squaredNorm();
                ++n;
            }
        }
        rep.head_residual_rms_mm = n > 0 ? std::sqrt(ss / static_cast<double>(n)) : 0;
        if (rep.stabilize.held_frames + rep.stabilize.none_frames > 0)
            rep.warnings.push_back(std::to_string(rep.stabilize.held_frames + rep.stabilize.none_frames) +
                                   " frame(s) without enough jig markers: last pose held");
    }
    if (progress) progress->update(4);
    take.metadata["cleaned"] = std::string("filter=") + rep.filter + " fill=" + rep.fill +
                               (rep.stabilized ? " stabilized" : "");
    return res;
}

std::string clean_report_json(const CleanReport& r, int indent) {
    using nlohmann::json;
    json j;
    j["frames"] = r.frames;
    j["markers"] = r.markers;
    j["rate_hz"] = r.rate_hz;
    j["filter"] = r.filter;
    j["fill"] = r.fill;
    j["totals"] = {{"outliers_rejected", r.rejected},
                   {"nan_samples", r.nan_samples},
                   {"gaps_found", r.gaps_found},
                   {"gaps_filled", r.gaps_filled},
                   {"samples_filled", r.samples_filled}};
    json per = json::array();
    for (const auto& m : r.per_marker) {
        per.push_back({{"name", m.name},
                       {"measured", m.measured},
                       {"nan_samples", m.nan_samples},
                       {"outliers_rejected", m.rejected},
                       {"gaps_found", m.fill.gaps_found},
                       {"gaps_filled", m.fill.gaps_filled},
                       {"samples_missing", m.fill.samples_missing},
                       {"samples_filled", m.fill.samples_filled},
                       {"filled_dct", m.fill.filled_dct},
                       {"filled_pca", m.fill.filled_pca},
                       {"gaps_too_long", m.fill.too_long},
                       {"gaps_unfillable", m.fill.unfillable},
                       {"coverage", m.fill.coverage},
                       {"fill_skipped", m.fill.skipped == FillSkip::None ? json(nullptr)
                                                                          : json(fill_skip_name(m.fill.skipped))}});
    }
    j["per_marker"] = per;
    json nf = json::array();
    for (const auto& m : r.per_marker)
        if (m.fill.skipped != FillSkip::None)
            nf.push_back({{"name", m.name},
                          {"reason", fill_skip_name(m.fill.skipped)},
                          {"coverage", m.fill.coverage},
                          {"gaps", m.fill.gaps_found},
                          {"samples_missing", m.fill.samples_missing}});
    j["not_filled"] = nf;
    j["min_coverage"] = r.min_coverage;
    j["measurement_sigma_mm"] = r.measurement_sigma_mm;
    j["jig"] = r.jig;
    j["jig_source"] = r.jig_source;
    if (r.stabilized) {
        const auto& s = r.stabilize;
        j["rigid"] = {{"stable", r.stable},
                      {"reference_frame", s.reference_frame},
                      {"frames_jig", s.jig_frames},
                      {"frames_degraded", s.degraded_frames},
                      {"frames_held", s.held_frames},
                      {"frames_none", s.none_frames},
                      {"residual_rms_mean_mm", s.rms_mean_mm},
                      {"residual_rms_p95_mm", s.rms_p95_mm},
                      {"residual_rms_max_mm", s.rms_max_mm},
                      {"jig_residual_rms_mean_mm", s.jig_rms_mean_mm},
                      {"head_markers_residual_rms_mm", r.head_residual_rms_mm}};
    }
    j["warnings"] = r.warnings;
    return j.dump(indent, ' ', false, nlohmann::json::error_handler_t::replace);
}

}  // namespace mofrag::clean
