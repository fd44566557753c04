#include <cstdio>
#include <memory>
#include <iostream>
#include <sstream>

#include "app/commands.h"
#include "clean/clean.h"
#include "core/error.h"
#include "core/progress.h"
#include "replay/layout_json.h"
#include "replay/take_io.h"

namespace mofrag::app {

namespace {

struct CleanArgs {
    std::string in, out, layout, jig, exclude, filter = "rts", fill = "auto";
    int max_gap = 100;
    double min_coverage = clean::GapFillOptions{}.min_coverage;
    bool stabilize = false, json = false;
};

std::vector<std::string> split_names(const std::string& s) {
    std::vector<std::string> out;
    std::stringstream ss(s);
    std::string item;
    while (std::getline(ss, item, ','))
        if (!item.empty()) out.push_back(item);
    return out;
}

int run_clean(const CleanArgs& a) {
    clean::CleanOptions o;
    const auto filter = clean::filter_mode_from_name(a.filter);
    if (!filter) throw UsageError("--filter must be kalman, rts or none, not '" + a.filter + "'");
    const auto fill = clean::fill_method_from_name(a.fill);
    if (!fill) throw UsageError("--fill must be auto, dct, pca or none, not '" + a.fill + "'");
    clean::set_filter_defaults(o, *filter);
    o.fill.method = *fill;
    o.fill.max_gap = a.max_gap;
    o.fill.min_coverage = a.min_coverage;
    o.exclude_names = split_names(a.exclude);
    o.stabilize = a.stabilize;
    o.jig_names = split_names(a.jig);
    std::string why;
    if (!o.valid(&why)) throw UsageError(why);

    Take take = replay::read_take(a.in);
    std::vector<std::string> warnings;
    if (!a.layout.empty()) {
        const MarkerLayout layout = replay::read_layout_json(a.layout);
        const std::vector<std::string> missing = clean::apply_layout(take, layout);
        if (!missing.empty() && static_cast<int>(missing.size()) == layout.size())
            throw UsageError(a.layout + ": names none of the " + std::to_string(take.marker_count()) +
                             " markers of " + a.in);
        if (!missing.empty()) {
            std::string list;
            for (size_t i = 0; i < missing.size() && i < 8; ++i) list += (i ? ", " : "") + missing[i];
            if (missing.size() > 8) list += ", …";
            warnings.push_back(a.layout + ": " + std::to_string(missing.size()) + " marker(s) not in the take: " + list);
        }
    }
    Progress progress("cleaning", 4);
    clean::CleanResult r = clean::clean(take, o, &progress);
    progress.finish();
    r.report.warnings.insert(r.report.warnings.begin(), warnings.begin(), warnings.end());
    replay::write_take(a.out, r.take);
    if (a.json) {
        std::cout << clean::clean_report_json(r.report) << '\n';
        return 0;
    }
    for (const auto& w : r.report.warnings) std::fprintf(stderr, "mofrag: warning: %s\n", w.c_str());
    const auto& rep = r.report;
    std::printf("%s -> %s: %lld frames, %d markers, %.6g Hz\n", a.in.c_str(), a.out.c_str(),
                static_cast<long long>(rep.frames), rep.markers, rep.rate_hz);
    std::printf("filter %s: %lld outliers rejected\n", rep.filter.c_str(), static_cast<long long>(rep.rejected));
    std::printf("fill %s: %d of %d gaps filled (%lld samples)\n", rep.fill.c_str(), rep.gaps_filled, rep.gaps_found,
                static_cast<long long>(rep.samples_filled));
    if (!rep.not_filled.empty()) {
        std::string list;
        for (const auto& m : rep.per_marker)
            if (m.fill.skipped != clean::FillSkip::None)
                list += (list.empty() ? "" : ", ") + m.name + " (" + clean::fill_skip_name(m.fill.skipped) + ")";
        std::printf("not filled: %s\n", list.c_str());
    }
    if (rep.stabilized) {
        std::printf("stabilized on %zu jig markers (%s) + %zu stable: rigid-fit RMS mean %.3f mm, p95 %.3f mm, max %.3f mm; "
                    "head markers residual %.3f mm RMS\n",
                    rep.jig.size(), rep.jig_source.c_str(), rep.stable.size(), rep.stabilize.rms_mean_mm,
                    rep.stabilize.rms_p95_mm, rep.stabilize.rms_max_mm, rep.head_residual_rms_mm);
    }
    return 0;
}

}  // namespace

void add_clean_command(CLI::App& app, Run& run) {
    auto* sub = app.add_subcommand("clean", "Filter, gap-fill and stabilise a take");
    auto a = std::make_shared<CleanArgs>();
    sub->add_option("in", a->in, "input take (.c3d, .trc)")->required();
    sub->add_option("out", a->out, "output take (.c3d, .trc)")->required();
    sub->add_option("--layout", a->layout, "LAYOUT.json with marker groups (jig, forehead, nose, …)");
    sub->add_option("--jig", a->jig, "comma-separated jig (rigid head) marker names");
    sub->add_option("--filter", a->filter, "kalman | rts | none (default rts)");
    sub->add_option("--fill", a->fill, "auto | dct | pca | none (default auto)");
    sub->add_option("--max-gap", a->max_gap, "longest gap filled, frames (default 100)");
    sub->add_option("--min-coverage", a->min_coverage,
                    "fill only markers with a position in at least this fraction of the frames (default 0.5; "
                    "0: all)");
    sub->add_option("--exclude", a->exclude,
                    "comma-separated markers never filled nor used to fill others (kept with their own samples)");
    sub->add_flag("--stabilize", a->stabilize, "remove rigid head motion (output in head space)");
    sub->add_flag("--json", a->json, "print the report as JSON");
    sub->callback([&run, a] { run = [a]() -> int { return run_clean(*a); }; });
}

}  // namespace mofrag::app
