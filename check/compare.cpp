#include "check/compare.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>

#include "core/error.h"
#include "replay/c3d.h"
#include "replay/json_file.h"
#include "replay/pc2.h"

namespace fs = std::filesystem;

namespace mofrag::check {

namespace {

using json = nlohmann::json;

std::string mm(double v) {
    char b[64];
    if (v != 0 && std::abs(v) < 0.01) std::snprintf(b, sizeof b, "%.2g mm", v);
    else std::snprintf(b, sizeof b, "%.3g mm", v);
    return b;
}

// Frame number of every row of a point cache, from a stats JSON's frame ranges; empty when the
// file does not have them (then rows are compared in order).
std::vector<std::int64_t> processed_frames(const json& stats) {
    std::vector<std::int64_t> out;
    if (!stats.contains("check") || !stats["check"].contains("frame_ranges")) return out;
    for (const auto& r : stats["check"]["frame_ranges"]) {
        if (!r.is_array() || r.size() != 2) return {};
        for (std::int64_t k = r[0].get<std::int64_t>(); k <= r[1].get<std::int64_t>(); ++k) out.push_back(k);
    }
    return out;
}

// "markers: cannot read the golden: PATH: byte N: what is wrong" (the error names the file).
std::string unreadable_golden(const char* what, const Error& e) {
    return std::string(what) + ": cannot read the golden: " + e.what();
}

std::int64_t count_of(const json& stats, const char* group, const char* key) {
    const json* j = &stats;
    if (group) {
        if (!stats.contains(group)) return 0;
        j = &stats[group];
    }
    return j->contains(key) && (*j)[key].is_number() ? (*j)[key].get<std::int64_t>() : 0;
}

void compare_markers(const Case& c, const CaseOutputs& out, CaseResult& r) {
    const Tolerances& t = c.tolerances;
    if (!t.marker_rms_mm && !t.marker_max_mm) return;
    if (c.goldens.markers.empty()) return;
    if (!fs::exists(c.goldens.markers)) {
        r.failures.push_back("markers: no golden " + c.goldens.markers.string() + " (run mofrag check --update)");
        return;
    }
    // Strict: a golden cut short (or damaged) would be compared over the frames left in it
    // and pass.
    Take g;
    try {
        replay::C3dReadOptions strict;
        strict.strict = true;
        g = replay::read_c3d(c.goldens.markers, strict);
    } catch (const Error& e) {
        r.failures.push_back(unreadable_golden("markers", e));
        return;
    }
    const Take o = replay::read_c3d(out.markers);
    struct PerMarker {
        std::string name;
        double rms = 0, max = 0;
        std::int64_t max_frame = 0, n = 0;
    };
    std::vector<PerMarker> per;
    std::vector<std::string> missing;
    for (int gi = 0; gi < g.layout.size(); ++gi) {
        const std::string& name = g.layout[gi].name;
        const auto oi = o.layout.index_of(name);
        if (!oi) {
            missing.push_back(name);
            continue;
        }
        PerMarker m;
        m.name = name;
        double sum = 0;
        for (std::int64_t row = 0; row < g.frame_count(); ++row) {
            const std::int64_t frame = g.first_frame + row;
            const std::int64_t orow = frame - o.first_frame;
            if (orow < 0 || orow >= o.frame_count()) continue;
            const MarkerFrame& gf = g.frames[static_cast<size_t>(row)];
            const MarkerFrame& of = o.frames[static_cast<size_t>(orow)];
            if (!gf.valid(gi) || !of.valid(*oi)) continue;
            const double d = (gf.P.row(gi) - of.P.row(*oi)).norm();
            sum += d * d;
            ++m.n;
            if (d > m.max || m.n == 1) {
                m.max = d;
                m.max_frame = frame;
            }
        }
        m.rms = m.n > 0 ? std::sqrt(sum / static_cast<double>(m.n)) : 0;
        per.push_back(m);
    }
    std::vector<std::string> extra;
    for (int oi = 0; oi < o.layout.size(); ++oi)
        if (!g.layout.index_of(o.layout[oi].name)) extra.push_back(o.layout[oi].name);
    for (const auto& name : missing) {
        std::string line = "marker " + name + ": in the golden, missing from the output";
        if (!extra.empty()) {
            line += " (the output has ";
            for (size_t i = 0; i < extra.size() && i < 3; ++i) line += (i ? ", " : "") + extra[i];
            line += extra.size() > 3 ? ", …)" : ")";
        }
        r.failures.push_back(line);
    }
    for (const auto& name : extra)
        if (missing.empty()) r.failures.push_back("marker " + name + ": in the output, not in the golden");

    const PerMarker* worst_rms = nullptr;
    const PerMarker* worst_max = nullptr;
    int over_rms = 0, over_max = 0;
    for (const auto& m : per) {
        if (!worst_rms || m.rms > worst_rms->rms) worst_rms = &m;
        if (!worst_max || m.max > worst_max->max) worst_max = &m;
        if (t.marker_rms_mm && m.rms > *t.marker_rms_mm) ++over_rms;
        if (t.marker_max_mm && m.max > *t.marker_max_mm) ++over_max;
    }
    json meas = json::object();
    if (worst_rms) meas["worst_rms"] = {{"marker", worst_rms->name}, {"rms_mm", worst_rms->rms}, {"frame", worst_rms->max_frame}};
    if (worst_max) meas["worst_max"] = {{"marker", worst_max->name}, {"max_mm", worst_max->max}, {"frame", worst_max->max_frame}};
    meas["compared"] = per.size();
    meas["missing"] = missing;
    r.measured["markers"] = meas;
    // "(N of M markers over; next A 0.3 mm, B 0.2 mm)": the runners-up by the same figure.
    const auto others = [&](int over, double tol, bool by_rms) {
        if (over <= 1) return std::string();
        std::vector<const PerMarker*> v;
        for (const auto& m : per)
            if ((by_rms ? m.rms : m.max) > tol) v.push_back(&m);
        std::sort(v.begin(), v.end(), [by_rms](const PerMarker* a, const PerMarker* b) {
            return by_rms ? a->rms > b->rms : a->max > b->max;
        });
        std::string s = " (" + std::to_string(over) + " of " + std::to_string(per.size()) + " markers over; next ";
        for (size_t i = 1; i < v.size() && i < 3; ++i)
            s += (i > 1 ? ", " : "") + v[i]->name + " " + mm(by_rms ? v[i]->rms : v[i]->max) +
                 (by_rms ? "" : " at frame " + std::to_string(v[i]->max_frame));
        return s + ")";
    };
    if (t.marker_rms_mm && worst_rms && worst_rms->rms > *t.marker_rms_mm)
        r.failures.push_back("marker " + worst_rms->name + ": RMS " + mm(worst_rms->rms) + " > " + mm(*t.marker_rms_mm) +
                             ", worst frame " + std::to_string(worst_rms->max_frame) +
                             others(over_rms, *t.marker_rms_mm, true));
    if (t.marker_max_mm && worst_max && worst_max->max > *t.marker_max_mm)
        r.failures.push_back("marker " + worst_max->name + ": max " + mm(worst_max->max) + " > " + mm(*t.marker_max_mm) +
                             " at frame " + std::to_string(worst_max->max_frame) +
                             others(over_max, *t.marker_max_mm, false));
}

void compare_mesh(const Case& c, const CaseOutputs& out, const json& out_stats, const json* golden_stats,
                  CaseResult& r) {
    const Tolerances& t = c.tolerances;
    if (!t.mesh_rms_mm && !t.mesh_max_mm) return;
    if (c.goldens.mesh.empty()) return;
    if (!fs::exists(c.goldens.mesh)) {
        r.failures.push_back("mesh: no golden " + c.goldens.mesh.string() + " (run mofrag check --update)");
        return;
    }
    if (out.mesh.empty()) {
        r.failures.push_back("mesh: no face was driven" + (out.face_note.empty() ? std::string() : ": " + out.face_note));
        return;
    }
    std::vector<Eigen::MatrixX3d> g;
    try {
        g = replay::read_pc2(c.goldens.mesh);
    } catch (const Error& e) {
        r.failures.push_back(unreadable_golden("mesh", e));
        return;
    }
    const std::vector<Eigen::MatrixX3d> o = replay::read_pc2(out.mesh);
    if (!g.empty() && !o.empty() && g[0].rows() != o[0].rows()) {
        r.failures.push_back("mesh: " + std::to_string(o[0].rows()) + " vertices, the golden has " +
                             std::to_string(g[0].rows()));
        return;
    }
    std::vector<std::int64_t> of = processed_frames(out_stats), gf;
    if (golden_stats) gf = processed_frames(*golden_stats);
    if (of.size() != o.size() || gf.size() != g.size()) {  // no frame numbers: in order
        of.resize(o.size());
        gf.resize(g.size());
        for (size_t k = 0; k < of.size(); ++k) of[k] = static_cast<std::int64_t>(k);
        for (size_t k = 0; k < gf.size(); ++k) gf[k] = static_cast<std::int64_t>(k);
    }
    std::map<std::int64_t, size_t> grow;
    for (size_t k = 0; k < gf.size(); ++k) grow[gf[k]] = k;
    double sum = 0, max = 0;
    std::int64_t n = 0, max_frame = 0;
    Eigen::Index max_vertex = 0;
    Eigen::VectorXd per_vertex_sq;
    std::int64_t frames = 0;
    for (size_t k = 0; k < of.size(); ++k) {
        auto it = grow.find(of[k]);
        if (it == grow.end()) continue;
        const Eigen::VectorXd d = (o[k] - g[it->second]).rowwise().norm();
        if (per_vertex_sq.size() == 0) per_vertex_sq = Eigen::VectorXd::Zero(d.size());
        per_vertex_sq += d.cwiseAbs2();
        ++frames;
        sum += d.squaredNorm();
        n += d.size();
        Eigen::Index v = 0;
        const double m = d.size() > 0 ? d.maxCoeff(&v) : 0;
        if (m > max) {
            max = m;
            max_vertex = v;
            max_frame = of[k];
        }
    }
    if (frames == 0) {
        r.failures.push_back("mesh: no frame in common with the golden");
        return;
    }
    const double rms = std::sqrt(sum / static_cast<double>(n));
    Eigen::Index worst_vertex = 0;
    per_vertex_sq.maxCoeff(&worst_vertex);
    const double worst_vertex_rms = std::sqrt(per_vertex_sq[worst_vertex] / static_cast<double>(frames));
    // Frame numbers are the source take's (as its file stores them) when known.
    const bool numbered = !processed_frames(out_stats).empty();
    r.measured["mesh"] = {{"rms_mm", rms},           {"max_mm", max},
                          {"max_vertex", max_vertex}, {"max_frame", max_frame},
                          {"worst_vertex", worst_vertex}, {"worst_vertex_rms_mm", worst_vertex_rms},
                          {"frames", frames}};
    const std::string frame_word = numbered ? "frame " : "row ";
    if (t.mesh_rms_mm && rms > *t.mesh_rms_mm)
        r.failures.push_back("mesh: RMS " + mm(rms) + " > " + mm(*t.mesh_rms_mm) + ", worst vertex " +
                             std::to_string(worst_vertex) + " (RMS " + mm(worst_vertex_rms) + "), worst " + frame_word +
                             std::to_string(max_frame));
    if (t.mesh_max_mm && max > *t.mesh_max_mm)
        r.failures.push_back("mesh: max " + mm(max) + " > " + mm(*t.mesh_max_mm) + " at vertex " +
                             std::to_string(max_vertex) + ", " + frame_word + std::to_string(max_frame));
}

void compare_counts(const Case& c, const json& o, const json* g, bool g_unreadable, CaseResult& r) {
    const Tolerances& t = c.tolerances;
    json meas = {{"frames", count_of(o, nullptr, "frames")},
                 {"dropped", count_of(o, nullptr, "dropped")},
                 {"predicted", count_of(o, "samples", "predicted")},
                 {"rejected", count_of(o, "samples", "rejected")}};
    double p99 = 0;
    if (o.contains("check") && o["check"].contains("process_p99_ms")) p99 = o["check"]["process_p99_ms"].get<double>();
    meas["process_p99_ms"] = p99;
    r.measured["counts"] = meas;
    if (t.latency_p99_ms && p99 > *t.latency_p99_ms) {
        char b[160];
        std::snprintf(b, sizeof b, "latency p99: %.3g ms > %.3g ms budget (chain + face per frame)", p99,
                      *t.latency_p99_ms);
        r.failures.push_back(b);
    }
    struct Count {
        const char* label;
        const char* group;
        const char* key;
        const std::optional<std::int64_t>& tol;
        const char* unit;
    };
    const Count counts[] = {{"frames", nullptr, "frames", t.frames, "frames processed"},
                            {"dropped", nullptr, "dropped", t.dropped, "frames dropped"},
                            {"predicted", "samples", "predicted", t.predicted, "samples predicted"},
                            {"rejected", "samples", "rejected", t.rejected, "samples rejected"}};
    bool any = false;
    for (const auto& k : counts) any = any || k.tol.has_value();
    if (!any || c.goldens.stats.empty() || g_unreadable) return;  // unreadable: said once already
    if (!g) {
        r.failures.push_back("stats: no golden " + c.goldens.stats.string() + " (run mofrag check --update)");
        return;
    }
    for (const auto& k : counts) {
        if (!k.tol) continue;
        const std::int64_t a = count_of(o, k.group, k.key), b = count_of(*g, k.group, k.key);
        const std::int64_t d = a > b ? a - b : b - a;
        if (d > *k.tol)
            r.failures.push_back(std::string(k.label) + ": " + std::to_string(a) + " " + k.unit + ", golden " +
                                 std::to_string(b) + " (differs by " + std::to_string(d) + " > " +
                                 std::to_string(*k.tol) + ")");
    }
}

// Why no golden of the case is compared under a tolerance and no budget applies ("" when
// something is compared): such a case proves nothing, so it fails rather than pass unseen.
std::string nothing_to_compare(const Case& c) {
    const Tolerances& t = c.tolerances;
    const Goldens& g = c.goldens;
    const bool marker_tol = t.marker_rms_mm || t.marker_max_mm, mesh_tol = t.mesh_rms_mm || t.mesh_max_mm;
    const bool count_tol = t.dropped || t.predicted || t.rejected || t.frames;
    if ((marker_tol && !g.markers.empty()) || (mesh_tol && !g.mesh.empty()) || (count_tol && !g.stats.empty()) ||
        t.latency_p99_ms)
        return "";
    const bool goldens = !g.markers.empty() || !g.mesh.empty() || !g.stats.empty();
    const bool tolerances = marker_tol || mesh_tol || count_tol;
    std::string why = "nothing to compare: ";
    if (!goldens && !tolerances) return why + "no goldens and no tolerances";
    if (!tolerances) return why + "no tolerances (the goldens are not compared)";
    if (!goldens) return why + "no goldens (the tolerances have nothing to apply to)";
    return why + "no tolerance applies to the case's goldens";
}

}  // namespace

CaseResult compare_case(const Case& c, const CaseOutputs& out) {
    CaseResult r;
    r.name = c.name;
    r.outputs = out;
    r.seconds = out.seconds;
    const json o = replay::read_json_file(out.stats);
    std::optional<json> g;
    bool g_unreadable = false;
    if (!c.goldens.stats.empty() && fs::exists(c.goldens.stats)) {
        try {
            g = replay::read_json_file(c.goldens.stats);
            if (!g->is_object()) throw FormatError(c.goldens.stats, "expected a JSON object (run statistics)");
        } catch (const Error& e) {
            r.failures.push_back(unreadable_golden("stats", e));
            g.reset();
            g_unreadable = true;
        }
    }
    compare_counts(c, o, g ? &*g : nullptr, g_unreadable, r);
    compare_markers(c, out, r);
    compare_mesh(c, out, o, g ? &*g : nullptr, r);
    if (const std::string why = nothing_to_compare(c); !why.empty()) r.failures.push_back(why);
    r.verdict = r.failures.empty() ? "pass" : "fail";
    return r;
}

}  // namespace mofrag::check
