#include <chrono>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "app/commands.h"
#include "core/error.h"
#include "core/progress.h"
#include "deform/deformer.h"
#include "deform/retarget.h"
#include "replay/json_file.h"
#include "replay/layout_json.h"
#include "replay/obj.h"
#include "replay/pc2.h"
#include "replay/take_io.h"

namespace mofrag::app {

namespace {

struct DeformArgs {
    std::string mesh, layout, markers, method = "bids", retarget, out, surface_out, surface_frames;
    long long neutral_frame = 0;
    int threads = 0;
    bool json = false;
};

std::vector<long long> parse_frames(const std::string& s) {
    std::vector<long long> out;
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
            throw UsageError("--surface-frames: '" + item + "' is not a frame index");
        }
    }
    return out;
}

// TARGET_POINTS.json: {"points":[{"name":…, "position":[x,y,z]} | {"name":…, "vertex":i}, …]}
// (mm, target mesh space); names are layout marker names.
std::vector<std::pair<int, Eigen::Vector3d>> read_target_points(const std::string& path, const MarkerLayout& layout,
                                                                const Mesh& mesh) {
    const nlohmann::json j = replay::read_json_file(path);
    if (!j.is_object() || !j.contains("points") || !j["points"].is_array())
        throw FormatError(path, "expected an object with a \"points\" array");
    std::vector<std::pair<int, Eigen::Vector3d>> out;
    std::set<int> seen;
    for (size_t i = 0; i < j["points"].size(); ++i) {
        const auto& p = j["points"][i];
        const std::string where = "points[" + std::to_string(i) + "]";
        if (!p.is_object() || !p.contains("name") || !p["name"].is_string())
            throw FormatError(path, where + " needs a string \"name\"");
        const std::string name = p["name"].get<std::string>();
        const auto row = layout.index_of(name);
        if (!row) throw FormatError(path, where + ": \"" + name + "\" is not a marker of the layout");
        if (!seen.insert(*row).second) throw FormatError(path, where + ": \"" + name + "\" given twice");
        Eigen::Vector3d x;
        if (p.contains("position")) {
            const auto& q = p["position"];
            if (!q.is_array() || q.size() != 3 || !q[0].is_number() || !q[1].is_number() || !q[2].is_number())
                throw FormatError(path, where + " (" + name + "): \"position\" must be [x, y, z]");
            x = {q[0].get<double>(), q[1].get<double>(), q[2].get<double>()};
            if (!x.allFinite()) throw FormatError(path, where + " (" + name + "): position is not finite");
        } else if (p.contains("vertex") && p["vertex"].is_number_integer()) {
            const auto v = p["vertex"].get<std::int64_t>();
            if (v < 0 || v >= mesh.vertex_count())
                throw FormatError(path, where + " (" + name + "): vertex " + std::to_string(v) + " is not in the mesh (" +
                                            std::to_string(mesh.vertex_count()) + " vertices)");
            x = mesh.V.row(static_cast<Eigen::Index>(v)).transpose();
        } else {
            throw FormatError(path, where + " (" + name + ") needs \"position\" or \"vertex\"");
        }
        out.emplace_back(*row, x);
    }
    if (out.size() < 4) throw FormatError(path, "needs at least 4 labelled points, has " + std::to_string(out.size()));
    return out;
}

nlohmann::json surface_json(const deform::Deformer& d, long long frame) {
    nlohmann::json patches = nlohmann::json::array();
    for (const auto& p : d.control_surface()) {
        nlohmann::json c = nlohmann::json::array();
        for (int r = 0; r < 10; ++r) c.push_back({p.control(r, 0), p.control(r, 1), p.control(r, 2)});
        patches.push_back({{"macro_triangle", p.macro_triangle},
                           {"sub_patch", p.sub_patch},
                           {"macro_markers", p.macro_markers},
                           {"control", c}});
    }
    return {{"frame", frame}, {"patches", patches}};
}

int run_deform(const DeformArgs& a) {
    const auto method = deform::method_from_name(a.method);
    if (!method) throw UsageError("--method must be bids, rbf or linear, not '" + a.method + "'");
    deform::DeformOptions options;
    options.threads = a.threads;
    std::string why;
    if (!options.valid(&why)) throw UsageError(why);
    const std::vector<long long> surface_frames = parse_frames(a.surface_frames);
    if (!surface_frames.empty() && a.surface_out.empty()) throw UsageError("--surface-frames needs --surface-out");
    if (!a.surface_out.empty() && *method != deform::Method::Bids)
        throw UsageError("--surface-out needs --method bids (the other methods have no control surface)");

    const Mesh mesh = replay::read_obj(a.mesh);
    const std::string mp = mesh_problem(mesh);
    if (!mp.empty()) throw FormatError(a.mesh, mp);
    const MarkerLayout layout = replay::read_layout_json(a.layout);
    Take take = replay::read_take(a.markers);
    const std::vector<std::string> missing = reorder_markers(take, layout);
    if (!missing.empty()) {
        std::string list;
        for (size_t i = 0; i < missing.size() && i < 8; ++i) list += (i ? ", " : "") + missing[i];
        if (missing.size() > 8) list += ", …";
        throw FormatError(a.markers, "take has no marker named " + list + " (" + std::to_string(missing.size()) +
                                         " of the " + std::to_string(layout.size()) + " markers of " + a.layout + ")");
    }
    if (take.frames.empty()) throw FormatError(a.markers, "take has no frames");
    if (a.neutral_frame < 0 || a.neutral_frame >= take.frame_count())
        throw UsageError("--neutral-frame " + std::to_string(a.neutral_frame) + " is outside the take (0.." +
                         std::to_string(take.frame_count() - 1) + ")");
    for (long long k : surface_frames)
        if (k >= take.frame_count())
            throw UsageError("--surface-frames: frame " + std::to_string(k) + " is outside the take (0.." +
                             std::to_string(take.frame_count() - 1) + ")");
    const MarkerFrame& neutral = take.frames[static_cast<size_t>(a.neutral_frame)];
    {
        std::string bad;
        for (int i = 0; i < layout.size(); ++i)
            if (!neutral.valid(i) || !neutral.P.row(i).allFinite()) bad += (bad.empty() ? "" : ", ") + layout[i].name;
        if (!bad.empty())
            throw FormatError(a.markers, "neutral frame " + std::to_string(a.neutral_frame) +
                                             " has no position for marker(s) " + bad + " (choose another --neutral-frame)");
    }
    Positions rest = neutral.P;
    std::unique_ptr<deform::RetargetWarp> warp;
    if (!a.retarget.empty()) {
        const auto pts = read_target_points(a.retarget, layout, mesh);
        Positions src(static_cast<Eigen::Index>(pts.size()), 3), dst(static_cast<Eigen::Index>(pts.size()), 3);
        for (size_t i = 0; i < pts.size(); ++i) {
            src.row(static_cast<Eigen::Index>(i)) = rest.row(pts[i].first);
            dst.row(static_cast<Eigen::Index>(i)) = pts[i].second.transpose();
        }
        warp = std::make_unique<deform::RetargetWarp>(src, dst);
        Positions warped;
        warp->apply(rest, warped);
        rest = warped;
    }
    deform::check_markers_on_mesh(mesh, rest, a.mesh);
    const auto t0 = std::chrono::steady_clock::now();
    auto d = deform::make_deformer(*method, mesh, layout, rest, options);
    const double setup_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

    nlohmann::json surfaces = nlohmann::json::array();
    if (!a.surface_out.empty()) surfaces.push_back(surface_json(*d, a.neutral_frame));

    const std::filesystem::path out(a.out);
    const bool to_dir = !a.out.empty() && (a.out.back() == '/' || std::filesystem::is_directory(out) ||
                                           out.extension() != ".pc2");
    std::unique_ptr<replay::Pc2Writer> pc2;
    if (to_dir) {
        std::error_code ec;
        std::filesystem::create_directories(out, ec);
        if (ec) throw IoError(out, "cannot create folder: " + ec.message());
    } else {
        pc2 = std::make_unique<replay::Pc2Writer>(out, mesh.vertex_count(), static_cast<float>(take.first_frame), 1.0f);
    }
    Eigen::MatrixX3d V(mesh.vertex_count(), 3);
    Positions P(layout.size(), 3);
    Mesh frame_mesh = mesh;
    std::int64_t held = 0;
    double deform_s = 0;
    const std::set<long long> wanted(surface_frames.begin(), surface_frames.end());
    Progress progress("deforming", take.frame_count());
    for (std::int64_t f = 0; f < take.frame_count(); ++f) {
        const MarkerFrame& fr = take.frames[static_cast<size_t>(f)];
        for (int i = 0; i < layout.size(); ++i) held += fr.valid(i) ? 0 : 1;
        const auto t1 = std::chrono::steady_clock::now();
        if (warp) warp->apply(fr.P, P);
        else P = fr.P;
        d->deform(P, fr.state, V);
        deform_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count();
        if (wanted.count(f)) surfaces.push_back(surface_json(*d, f));
        if (pc2) {
            pc2->write(V);
        } else {
            char name[32];
            std::snprintf(name, sizeof name, "frame_%06lld.obj", static_cast<long long>(f));
            frame_mesh.V = V;
            replay::write_obj(out / name, frame_mesh);
        }
        progress.update(f + 1);
    }
    progress.finish();
    if (pc2) pc2->close();
    if (!a.surface_out.empty()) {
        nlohmann::json s;
        s["order"] = "b300,b210,b201,b120,b111,b102,b030,b021,b012,b003";
        s["units"] = "mm";
        s["markers"] = layout.names();
        nlohmann::json tris = nlohmann::json::array();
        const Eigen::MatrixX3i T = d->control_triangles();
        for (Eigen::Index t = 0; t < T.rows(); ++t) tris.push_back({T(t, 0), T(t, 1), T(t, 2)});
        s["triangles"] = tris;
        s["frames"] = surfaces;
        std::ofstream so(a.surface_out);
        if (!so) throw IoError(a.surface_out, "cannot open for writing");
        so << s.dump() << '\n';
        if (!so) throw IoError(a.surface_out, "write failed");
    }
    const double ms = take.frame_count() > 0 ? 1e3 * deform_s / static_cast<double>(take.frame_count()) : 0;
    if (a.json) {
        nlohmann::json j = {{"method", a.method},
                            {"frames", take.frame_count()},
                            {"vertices", mesh.vertex_count()},
                            {"markers", layout.size()},
                            {"control_triangles", d->control_triangles().rows()},
                            {"neutral_frame", a.neutral_frame},
                            {"retargeted", static_cast<bool>(warp)},
                            {"held_samples", held},
                            {"setup_s", setup_s},
                            {"deform_ms_per_frame", ms},
                            {"out", a.out}};
        if (!a.surface_out.empty()) j["surface_out"] = a.surface_out;
        std::cout << j.dump() << '\n';
        return 0;
    }
    std::printf("%s -> %s: %lld frames, %d vertices, %d markers (%s, %lld control triangles)\n", a.markers.c_str(),
                a.out.c_str(), static_cast<long long>(take.frame_count()), mesh.vertex_count(), layout.size(),
                a.method.c_str(), static_cast<long long>(d->control_triangles().rows()));
    std::printf("set-up %.3f s, %.3f ms per frame; %lld marker samples without a position were held\n", setup_s, ms,
                static_cast<long long>(held));
    return 0;
}

}  // namespace

void add_deform_command(CLI::App& app, Run& run) {
    auto* sub = app.add_subcommand("deform", "Drive a face mesh from markers with the BIDs deformer");
    auto a = std::make_shared<DeformArgs>();
    sub->add_option("--mesh", a->mesh, "NEUTRAL.obj: the mesh at rest (mm, marker space unless --retarget)")->required();
    sub->add_option("--layout", a->layout, "LAYOUT.json: marker names, groups, optional triangles")->required();
    sub->add_option("--markers", a->markers, "TAKE.c3d (or .trc) with the layout's markers")->required();
    sub->add_option("--method", a->method, "bids | rbf | linear (default bids)");
    sub->add_option("--neutral-frame", a->neutral_frame, "take frame (0 = first) whose markers match the mesh at rest");
    sub->add_option("--retarget", a->retarget,
                    "TARGET_POINTS.json {\"points\":[{\"name\":…,\"position\":[x,y,z]} or {\"name\":…,\"vertex\":i}]}");
    sub->add_option("--out", a->out, "OUT.pc2 point cache, or OUT_DIR/ for one OBJ per frame")->required();
    sub->add_option("--surface-out", a->surface_out, "also write the control surface (Bézier nets) as JSON");
    sub->add_option("--surface-frames", a->surface_frames, "frames K,L,… (0-based) to add to --surface-out");
    sub->add_option("--threads", a->threads, "threads for reconstruction (0 = all)");
    sub->add_flag("--json", a->json, "print the summary as JSON");
    sub->callback([&run, a] { run = [a]() -> int { return run_deform(*a); }; });
}

}  // namespace mofrag::app
