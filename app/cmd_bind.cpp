#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <nlohmann/json.hpp>

#include "app/commands.h"
#include "capture/recorder.h"
#include "bind/bind.h"
#include "core/error.h"
#include "replay/frame_range.h"
#include "replay/obj.h"
#include "replay/take_io.h"

namespace mofrag::app {

namespace {

struct BindArgs {
    std::string mesh, markers, landmarks, up_axis = "auto", units = "auto", out, preview, jig;
    std::optional<long long> neutral_frame;
    std::string frames;
    double flag_mm = 3;
    bool json = false;
};

int run_bind(const BindArgs& a) {
    bind::BindOptions o;
    if (a.up_axis == "x" || a.up_axis == "y" || a.up_axis == "z") o.up_axis = a.up_axis[0];
    else if (a.up_axis != "auto") throw UsageError("--up-axis must be auto, x, y or z, not '" + a.up_axis + "'");
    if (a.units == "mm") o.mesh_units_mm = 1;
    else if (a.units == "cm") o.mesh_units_mm = 10;
    else if (a.units == "m") o.mesh_units_mm = 1000;
    else if (a.units != "auto") throw UsageError("--units must be auto, mm, cm or m, not '" + a.units + "'");
    o.flag_mm = a.flag_mm;
    if (!a.jig.empty()) {
        // Comma-separated take marker names, or "none" for a take without a head band.
        std::vector<std::string> names;
        if (a.jig != "none") {
            size_t p = 0;
            while (p <= a.jig.size()) {
                const size_t q = std::min(a.jig.find(',', p), a.jig.size());
                if (q > p) names.push_back(a.jig.substr(p, q - p));
                p = q + 1;
            }
            if (names.empty()) throw UsageError("--jig needs marker names (NAME,NAME,NAME) or none");
        }
        o.jig_names = names;
    }
    std::string why;
    if (!o.valid(&why)) throw UsageError(why);
    if (!a.landmarks.empty()) o.landmarks = bind::read_landmarks(a.landmarks);
    // Both outputs are checked before the fit, and the binding is written last: a preview
    // that cannot be written leaves no binding behind.
    capture::check_output_writable(a.out);
    if (!a.preview.empty()) capture::check_output_writable(a.preview);
    std::fprintf(stderr, "bind: reading %s and %s\n", a.mesh.c_str(), a.markers.c_str());
    const Mesh mesh = replay::read_obj(a.mesh);
    const Take whole = replay::read_take(a.markers);
    const Take take = a.frames.empty() ? whole : replay::cut_take(whole, replay::parse_frame_range(a.frames));
    // --neutral-frame is a frame number; bind works on rows of the (cut) take.
    if (a.neutral_frame) o.neutral_frame = replay::frame_row(take, *a.neutral_frame, "--neutral-frame");
    const std::int64_t cut_rows = take.first_frame - whole.first_frame;
    bind::BindResult r = bind::bind_take(mesh, a.mesh, take, a.markers, o,
                                               [](const std::string& s) { std::fprintf(stderr, "%s\n", s.c_str()); });
    if (!a.preview.empty()) {
        Mesh mm = mesh;
        mm.V *= r.binding.mesh_units_mm;
        bind::write_preview(a.preview, mm, r);
    }
    r.binding.neutral_frame += cut_rows;  // the binding file keeps the row of the take file
    bind::write_binding(a.out, r.binding);
    const bind::Binding& b = r.binding;
    if (a.json) {
        nlohmann::json markers = nlohmann::json::array();
        for (const auto& m : b.markers)
            markers.push_back({{"name", m.name}, {"group", std::string(group_name(m.group))}, {"vertex", m.vertex},
                               {"distance_mm", m.distance_mm}});
        nlohmann::json jig = nlohmann::json::array();
        for (const auto& j : b.jig) jig.push_back(j.name);
        nlohmann::json j{{"out", a.out},
                         {"mesh_units_mm", b.mesh_units_mm},
                         {"up_axis", std::string(1, b.up_axis)},
                         {"neutral_frame", replay::frame_number(whole, b.neutral_frame)},
                         {"scale", b.take_to_mesh.scale},
                         {"markers", markers},
                         {"jig", jig},
                         {"band_confidence", r.band_confidence},
                         {"median_mm", r.median_mm},
                         {"rms_mm", r.rms_mm},
                         {"max_mm", r.max_mm},
                         {"flag_mm", o.flag_mm},
                         {"flagged", r.flagged},
                         {"left_out", r.left_out},
                         {"units", r.units_note},
                         {"up", r.up_note},
                         {"neutral", r.neutral_note},
                         {"jig_note", r.jig_note}};
        if (!a.preview.empty()) j["preview"] = a.preview;
        std::cout << j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace) << '\n';
        return 0;
    }
    std::printf("%s -> %s: %zu face markers, %zu jig markers\n", a.markers.c_str(), a.out.c_str(), b.markers.size(),
                b.jig.size());
    std::printf("mesh: %s; %s\n", r.units_note.c_str(), r.up_note.c_str());
    std::printf("neutral: %s\n", r.neutral_note.c_str());
    std::printf("face: %s\n", r.landmarks_note.c_str());
    std::printf("jig: %s\n", r.jig_note.c_str());
    if (!r.left_out.empty()) {
        std::string list;
        for (const auto& n : r.left_out) list += " " + n;
        std::printf("left out (seen in fewer than half of the frames):%s\n", list.c_str());
    }
    std::printf("take -> mesh: scale %.4f; fit %.2f mm trimmed RMS", b.take_to_mesh.scale, r.best_score_mm);
    if (std::isfinite(r.second_score_mm)) std::printf(" (next distinct pose %.2f mm)", r.second_score_mm);
    std::printf("\n");
    std::printf("distance to the surface: median %.2f mm, RMS %.2f mm, max %.2f mm\n", r.median_mm, r.rms_mm,
                r.max_mm);
    for (const auto& m : b.markers)
        std::printf("  %-16s %-10s vertex %6d  %6.2f mm%s\n", m.name.c_str(), std::string(group_name(m.group)).c_str(),
                    m.vertex, m.distance_mm, m.distance_mm > o.flag_mm ? "  FLAGGED" : "");
    if (!r.flagged.empty()) {
        std::string list;
        for (const auto& n : r.flagged) list += " " + n;
        std::printf("%zu marker(s) more than %g mm from the surface:%s\n", r.flagged.size(), o.flag_mm, list.c_str());
    }
    if (!a.preview.empty()) std::printf("preview: %s\n", a.preview.c_str());
    return 0;
}

}  // namespace

void add_bind_command(CLI::App& app, Run& run) {
    auto* sub = app.add_subcommand("bind", "Bind a take's markers to a face mesh (writes a binding JSON)");
    auto a = std::make_shared<BindArgs>();
    sub->add_option("--mesh", a->mesh, "M.obj: the face mesh (any units, any up axis)")->required();
    sub->add_option("--markers", a->markers, "TAKE.c3d or .trc with the actor's markers")->required();
    sub->add_option("--neutral-frame", a->neutral_frame, "frame number (as the take stores it) of the neutral face (default: chosen)");
    sub->add_option("--frames", a->frames, "A:B: bind on frames A..B only (inclusive frame numbers; A: or :B open)");
    sub->add_option("--landmarks", a->landmarks, "L.json {\"MARKER\": VERTEX, …} to fix the initial guess");
    sub->add_option("--up-axis", a->up_axis, "the mesh's up axis: auto, x, y or z")->capture_default_str();
    sub->add_option("--units", a->units, "the mesh's units: auto, mm, cm or m")->capture_default_str();
    sub->add_option("--jig", a->jig, "the head band's markers, NAME,NAME,NAME (default: the most rigid; none: no band)");
    sub->add_option("--flag", a->flag_mm, "flag markers farther than this from the surface, mm")->capture_default_str();
    sub->add_option("--out", a->out, "BINDING.json to write")->required();
    sub->add_option("--preview", a->preview, "PNG check image: the markers over the mesh, front and side");
    sub->add_flag("--json", a->json, "print the summary as JSON");
    sub->callback([&run, a] { run = [a]() -> int { return run_bind(*a); }; });
}

}  // namespace mofrag::app
