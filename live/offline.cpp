#include "live/offline.h"

#include <cstdio>
#include <fstream>
#include <set>

#include "core/error.h"
#include "core/mesh.h"
#include "live/faces.h"
#include "live/sinks.h"
#include "live/sources.h"
#include "replay/json_file.h"
#include "replay/layout_json.h"
#include "replay/obj.h"
#include "replay/take_io.h"

namespace mofrag::live {

EngineOptions clean_input_options() {
    EngineOptions o;
    o.pipeline.filter = false;
    o.pipeline.stabilize = false;
    o.deform.threads = 0;  // offline: every core
    return o;
}

RunReport write_face_pc2(const Take& take, std::shared_ptr<const deform::FaceBinding> face,
                         const std::filesystem::path& out, const EngineOptions& options, const Pc2Output& output) {
    if (!face) throw UsageError(out.string() + ": a point cache needs a face to deform");
    ManualClock clock;  // unpaced and deterministic
    Engine engine(take.layout, take.rate_hz, options, std::move(face), &clock);
    Pacing pacing;
    pacing.clock = &clock;
    TakeSource source(take, pacing);
    StatsSink stats;
    Pc2Sink pc2(out, 0, 1, output);
    engine.add_sink(&stats);
    engine.add_sink(&pc2);
    engine.run(source);
    return stats.report();
}

}  // namespace mofrag::live


namespace mofrag::live {

namespace {

namespace fs = std::filesystem;

// TARGET_POINTS.json: {"points":[{"name":…, "position":[x,y,z]} | {"name":…, "vertex":i}, …]}
// (mm, target mesh space); names are layout marker names.
std::vector<std::pair<int, Eigen::Vector3d>> read_target_points(const fs::path& path, const MarkerLayout& layout,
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

nlohmann::json surface_json(const deform::Deformer& d, std::int64_t frame) {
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

// One OBJ per frame in a folder.
class ObjFolderSink final : public Sink {
public:
    ObjFolderSink(fs::path dir, const Mesh& mesh) : dir_(std::move(dir)), mesh_(mesh) {}
    bool needs_face(const EngineFrame&) const noexcept override { return true; }
    void frame(const EngineFrame& f) noexcept override {
        try {
            char name[32];
            std::snprintf(name, sizeof name, "frame_%06lld.obj", static_cast<long long>(f.sequence));
            mesh_.V = *f.V;
            replay::write_obj(dir_ / name, mesh_);
        } catch (const std::exception& e) {
            if (error_.empty()) error_ = e.what();
        }
    }
    void end() override {
        if (!error_.empty()) throw IoError(dir_, error_);
    }

private:
    fs::path dir_;
    Mesh mesh_;
    std::string error_;
};

// The control surface at chosen frames.
class SurfaceSink final : public Sink {
public:
    /// frames: rows of the take; the surfaces are numbered first_frame + row.
    SurfaceSink(const Engine& engine, std::set<std::int64_t> frames, std::int64_t first_frame)
        : engine_(engine), frames_(std::move(frames)), first_frame_(first_frame) {}
    bool needs_face(const EngineFrame& f) const noexcept override { return frames_.count(f.sequence) > 0; }
    void frame(const EngineFrame& f) noexcept override {
        if (!frames_.count(f.sequence)) return;
        try {
            out.push_back(surface_json(engine_.face()->deformer(), first_frame_ + f.sequence));
        } catch (...) {
        }
    }
    nlohmann::json out = nlohmann::json::array();

private:
    const Engine& engine_;
    std::set<std::int64_t> frames_;
    std::int64_t first_frame_ = 0;
};

void write_surface(const fs::path& path, const Engine& engine, const MarkerLayout& layout, nlohmann::json frames) {
    nlohmann::json s;
    s["order"] = "b300,b210,b201,b120,b111,b102,b030,b021,b012,b003";
    s["units"] = "mm";
    s["markers"] = layout.names();
    nlohmann::json tris = nlohmann::json::array();
    const Eigen::MatrixX3i T = engine.face()->deformer().control_triangles();
    for (Eigen::Index t = 0; t < T.rows(); ++t) tris.push_back({T(t, 0), T(t, 1), T(t, 2)});
    s["triangles"] = tris;
    s["frames"] = std::move(frames);
    std::ofstream so(path);
    if (!so) throw IoError(path, "cannot open for writing");
    so << s.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace) << '\n';
    if (!so) throw IoError(path, "write failed");
}

// Row of the neutral frame in the (cut) take: --neutral-frame is a frame number.
std::int64_t neutral_row(const DeformJob& job, const Take& take) {
    return job.neutral_frame ? replay::frame_row(take, *job.neutral_frame, "--neutral-frame") : 0;
}

void check_surface_frames(const DeformJob& job, const Take& take) {
    for (std::int64_t k : job.surface_frames) replay::frame_row(take, k, "--surface-frames: frame");
}

// The take's markers in layout order, its neutral frame checked.
Take load_deform_take(const DeformJob& job, const MarkerLayout& layout) {
    Take take = replay::read_take(job.markers);
    const std::vector<std::string> missing = reorder_markers(take, layout);
    if (!missing.empty()) {
        std::string list;
        for (size_t i = 0; i < missing.size() && i < 8; ++i) list += (i ? ", " : "") + missing[i];
        if (missing.size() > 8) list += ", …";
        throw FormatError(job.markers, "take has no marker named " + list + " (" + std::to_string(missing.size()) +
                                           " of the " + std::to_string(layout.size()) + " markers of " +
                                           job.layout.string() + ")");
    }
    if (take.frames.empty()) throw FormatError(job.markers, "take has no frames");
    take = replay::cut_take(std::move(take), job.frames);
    check_surface_frames(job, take);
    const MarkerFrame& neutral = take.frames[static_cast<size_t>(neutral_row(job, take))];
    std::string bad;
    for (int i = 0; i < layout.size(); ++i)
        if (!neutral.valid(i) || !neutral.P.row(i).allFinite()) bad += (bad.empty() ? "" : ", ") + layout[i].name;
    if (!bad.empty())
        throw FormatError(job.markers, "neutral frame " + std::to_string(replay::frame_number(take, neutral_row(job, take))) +
                                           " has no position for marker(s) " + bad + " (choose another --neutral-frame)");
    return take;
}

// The face: the layout's markers at their neutral-frame positions (warped onto the mesh).
deform::FaceBinding deform_binding(const DeformJob& job, const Mesh& mesh, const MarkerLayout& layout, const Take& take) {
    deform::FaceBinding b;
    b.name = job.mesh.filename().string();
    b.mesh = std::make_shared<const Mesh>(mesh);
    b.face = layout;
    b.rest = take.frames[static_cast<size_t>(neutral_row(job, take))].P;
    if (job.retarget) {
        const auto pts = read_target_points(*job.retarget, layout, mesh);
        Positions src(static_cast<Eigen::Index>(pts.size()), 3), dst(static_cast<Eigen::Index>(pts.size()), 3);
        for (size_t i = 0; i < pts.size(); ++i) {
            src.row(static_cast<Eigen::Index>(i)) = b.rest.row(pts[i].first);
            dst.row(static_cast<Eigen::Index>(i)) = pts[i].second.transpose();
        }
        auto warp = std::make_shared<const deform::RetargetWarp>(src, dst);
        Positions warped;
        warp->apply(b.rest, warped);
        b.rest = warped;
        b.warp = std::move(warp);
    }
    deform::check_markers_on_mesh(mesh, b.rest, job.mesh.string());
    b.rigid_parts = deform::find_rigid_parts(mesh, b.rest);
    return b;
}

}  // namespace

DeformSummary deform_take(const DeformJob& job) {
    if (job.surface_out && job.method != deform::Method::Bids)
        throw UsageError("--surface-out needs --method bids (the other methods have no control surface)");
    if (!job.surface_frames.empty() && !job.surface_out) throw UsageError("--surface-frames needs --surface-out");
    std::shared_ptr<const deform::FaceBinding> face;
    Take take;
    MarkerLayout layout;
    EngineOptions o = clean_input_options();
    if (job.binding) {
        if (!job.mesh.empty() || !job.layout.empty())
            throw UsageError("--binding holds the mesh and the layout: give --binding or --mesh/--layout, not both");
        if (job.retarget) throw UsageError("--binding holds its own retargeting: --retarget does not go with it");
        if (job.neutral_frame)
            throw UsageError("--binding holds its own rest pose: --neutral-frame does not go with it");
        face = load_face("none", std::nullopt, std::nullopt, job.binding);
        take = replay::read_take(job.markers);
        if (take.frames.empty()) throw FormatError(job.markers, "take has no frames");
        require_face_markers(*face, take.layout, job.markers.string(), job.binding->string());
        take = replay::cut_take(std::move(take), job.frames);
        check_surface_frames(job, take);
        layout = face->face;
        // Raw capture-space markers: the head comes out on the jig (head space = mesh space,
        // from jig_rest); no filter, and no stable skin markers joining the fit.
        o.pipeline.stabilize = true;
        o.pipeline.auto_stable_count = 0;
    } else {
        if (job.mesh.empty() || job.layout.empty()) throw UsageError("deform needs --mesh and --layout, or --binding");
        const Mesh mesh = replay::read_obj(job.mesh);
        const std::string mp = mesh_problem(mesh);
        if (!mp.empty()) throw FormatError(job.mesh, mp);
        layout = replay::read_layout_json(job.layout);
        take = load_deform_take(job, layout);
        face = std::make_shared<const deform::FaceBinding>(deform_binding(job, mesh, layout, take));
    }
    const Mesh& mesh = *face->mesh;
    o.method = job.method;
    o.deform.threads = job.threads;
    o.deform.unfold = job.unfold;
    SteadyClock clock;
    const double t0 = clock.now_s();
    Engine engine(take.layout, take.rate_hz, o, face, &clock);
    DeformSummary sum;
    sum.setup_s = clock.now_s() - t0;
    StatsSink stats;
    engine.add_sink(&stats);
    const std::string out = job.out.string();
    const bool to_dir = !out.empty() && (out.back() == '/' || fs::is_directory(job.out) || job.out.extension() != ".pc2");
    std::unique_ptr<Sink> writer;
    if (to_dir) {
        std::error_code ec;
        fs::create_directories(job.out, ec);
        if (ec) throw IoError(job.out, "cannot create folder: " + ec.message());
        writer = std::make_unique<ObjFolderSink>(job.out, mesh);
    } else {
        writer = std::make_unique<Pc2Sink>(job.out, static_cast<float>(take.first_frame), 1.0f, job.pc2);
    }
    engine.add_sink(writer.get());
    std::set<std::int64_t> wanted;  // rows of the take
    for (std::int64_t k : job.surface_frames) wanted.insert(replay::frame_row(take, k, "--surface-frames: frame"));
    SurfaceSink surfaces(engine, wanted, take.first_frame);
    const std::int64_t neutral = job.binding ? 0 : neutral_row(job, take);
    sum.neutral_frame = replay::frame_number(take, neutral);
    if (job.surface_out) {
        surfaces.out.push_back(surface_json(engine.face()->deformer(), sum.neutral_frame));  // the rest pose
        engine.add_sink(&surfaces);
    }
    Pacing pacing;
    pacing.clock = &clock;
    TakeSource source(take, pacing);
    engine.run(source);
    if (job.surface_out) write_surface(*job.surface_out, engine, layout, std::move(surfaces.out));
    const RunReport r = stats.report();
    sum.frames = r.frames;
    sum.vertices = mesh.vertex_count();
    sum.markers = layout.size();
    sum.control_triangles = engine.face()->deformer().control_triangles().rows();
    sum.retargeted = face->warp != nullptr;
    sum.held_samples = r.occluded;
    sum.deform_ms_per_frame = r.face.mean_ms;
    return sum;
}

}  // namespace mofrag::live
