#include <cstdio>
#include <iostream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "app/commands.h"
#include "app/pc2_units.h"
#include "core/error.h"
#include "live/offline.h"

namespace mofrag::app {

namespace {

struct DeformArgs {
    std::string mesh, layout, binding, markers, method = "bids", retarget, out, surface_out, surface_frames, units = "mesh", frames;
    std::optional<long long> neutral_frame;
    int threads = 0;
    bool no_unfold = false, unfold = false;
    bool with_head = false;
    bool json = false;
};

std::vector<std::int64_t> parse_frames(const std::string& s) {
    std::vector<std::int64_t> out;
    std::stringstream ss(s);
    std::string item;
    while (std::getline(ss, item, ',')) {
        if (item.empty()) continue;
        try {
            size_t used = 0;
            const long long k = std::stoll(item, &used);
            if (used != item.size() || k < 0) throw std::invalid_argument(item);
            out.push_back(k);
        } catch (const std::exception&) {
            throw UsageError("--surface-frames: '" + item + "' is not a frame number");
        }
    }
    return out;
}

int run_deform(const DeformArgs& a) {
    const auto method = deform::method_from_name(a.method);
    if (!method) throw UsageError("--method must be bids, rbf or linear, not '" + a.method + "'");
    deform::DeformOptions options;
    options.threads = a.threads;
    std::string why;
    if (!options.valid(&why)) throw UsageError(why);
    live::DeformJob job;
    job.mesh = a.mesh;
    job.layout = a.layout;
    if (!a.binding.empty()) job.binding = a.binding;
    job.markers = a.markers;
    job.method = *method;
    job.neutral_frame = a.neutral_frame;
    if (!a.frames.empty()) job.frames = replay::parse_frame_range(a.frames);
    if (!a.retarget.empty()) job.retarget = a.retarget;
    job.out = a.out;
    if (!a.surface_out.empty()) job.surface_out = a.surface_out;
    job.surface_frames = parse_frames(a.surface_frames);
    job.threads = a.threads;
    job.unfold = a.unfold && !a.no_unfold;
    const bool to_pc2 = job.out.extension() == ".pc2";
    if (a.with_head && a.binding.empty()) throw UsageError("--with-head needs --binding (the head moves only on a bound take)");
    const Pc2Units units = pc2_units(a.units, a.binding.empty() ? std::nullopt : std::optional<std::string>(a.binding), false);
    if (to_pc2) {
        job.pc2.mm_per_unit = units.mm_per_unit;
        job.pc2.with_head = a.with_head;
        if (!a.binding.empty() && !a.with_head) job.pc2.head_csv = head_csv_beside(job.out);
    }
    const live::DeformSummary s = live::deform_take(job);
    // Said once the cache is written (a failed run's one line stays the only one).
    if (to_pc2 && !units.note.empty()) std::fprintf(stderr, "mofrag: note: %s\n", units.note.c_str());
    if (a.json) {
        nlohmann::json j = {{"method", a.method},
                            {"frames", s.frames},
                            {"vertices", s.vertices},
                            {"markers", s.markers},
                            {"control_triangles", s.control_triangles},
                            {"neutral_frame", s.neutral_frame},
                            {"retargeted", s.retargeted},
                            {"binding", a.binding},
                            {"held_samples", s.held_samples},
                            {"setup_s", s.setup_s},
                            {"deform_ms_per_frame", s.deform_ms_per_frame},
                            {"out", a.out}};
        if (!a.surface_out.empty()) j["surface_out"] = a.surface_out;
        if (to_pc2) j["pc2_units"] = units.name;
        if (!job.pc2.head_csv.empty()) j["head_csv"] = job.pc2.head_csv.string();
        std::cout << j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace) << '\n';
        return 0;
    }
    std::printf("%s -> %s: %lld frames, %d vertices, %d markers (%s, %lld control triangles)\n", a.markers.c_str(),
                a.out.c_str(), static_cast<long long>(s.frames), s.vertices, s.markers, a.method.c_str(),
                static_cast<long long>(s.control_triangles));
    std::printf("set-up %.3f s, %.3f ms per frame; %lld marker samples without a position were held\n", s.setup_s,
                s.deform_ms_per_frame, static_cast<long long>(s.held_samples));
    return 0;
}

}  // namespace

void add_deform_command(CLI::App& app, Run& run) {
    auto* sub = app.add_subcommand("deform", "Drive a face mesh from markers with the BIDs deformer");
    auto a = std::make_shared<DeformArgs>();
    sub->add_option("--mesh", a->mesh, "NEUTRAL.obj: the mesh at rest (mm, marker space unless --retarget)");
    sub->add_option("--layout", a->layout, "LAYOUT.json: marker names, groups, optional triangles");
    sub->add_option("--binding", a->binding,
                    "BINDING.json from `mofrag bind` (instead of --mesh/--layout: the take in capture space)");
    sub->add_option("--markers", a->markers, "TAKE.c3d (or .trc) with the layout's markers")->required();
    sub->add_option("--method", a->method, "bids | rbf | linear (default bids)");
    sub->add_option("--neutral-frame", a->neutral_frame,
                    "frame number (as the take stores it) whose markers match the mesh at rest (default: the first)");
    sub->add_option("--frames", a->frames, "A:B: deform only frames A..B (inclusive frame numbers; A: or :B open)");
    sub->add_option("--retarget", a->retarget,
                    "TARGET_POINTS.json {\"points\":[{\"name\":…,\"position\":[x,y,z]} or {\"name\":…,\"vertex\":i}]}");
    sub->add_option("--out", a->out, "OUT.pc2 point cache, or OUT_DIR/ for one OBJ per frame")->required();
    sub->add_option("--surface-out", a->surface_out, "also write the control surface (Bézier nets) as JSON");
    sub->add_option("--surface-frames", a->surface_frames, "frame numbers K,L,… to add to --surface-out");
    sub->add_option("--threads", a->threads, "threads for reconstruction (0 = all)");
    sub->add_option("--units", a->units,
                    "mm | cm | m | mesh: units of OUT.pc2 (default mesh: the OBJ's own, from --binding; mm without one)");
    sub->add_flag("--with-head", a->with_head,
                  "with --binding: bake the head's motion into OUT.pc2 (else it goes to OUT.head.csv beside it)");
    sub->add_flag("--unfold", a->unfold, "relax skin that folds over until it unfolds (off by default: it can pop from frame to frame)");
    sub->add_flag("--no-unfold", a->no_unfold, "keep skin that folds over as the deformer gives it (the default)");
    sub->add_flag("--json", a->json, "print the summary as JSON");
    sub->callback([&run, a] { run = [a]() -> int { return run_deform(*a); }; });
}

}  // namespace mofrag::app
