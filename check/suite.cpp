#include "check/suite.h"

#include <set>

#include "core/error.h"
#include "replay/json_file.h"

namespace fs = std::filesystem;

namespace mofrag::check {

namespace {

using json = nlohmann::json;

// Reads the keys of one JSON object strictly: a key that is not asked for is an error (a
// misspelt tolerance would otherwise silently not apply).
class Keys {
public:
    Keys(const json& j, std::string where, const fs::path& file) : j_(j), where_(std::move(where)), file_(file) {
        if (!j_.is_object()) fail("expected an object, found " + std::string(j_.type_name()));
    }
    [[noreturn]] void fail(const std::string& what) const { throw FormatError(file_, where_ + ": " + what); }
    const json* get(const std::string& key) {
        seen_.insert(key);
        auto it = j_.find(key);
        if (it == j_.end() || it->is_null()) return nullptr;
        return &*it;
    }
    bool has(const std::string& key) const { return j_.contains(key); }
    bool boolean(const std::string& key, bool def) {
        const json* v = get(key);
        if (!v) return def;
        if (!v->is_boolean()) fail("'" + key + "' must be true or false");
        return v->get<bool>();
    }
    std::optional<double> number(const std::string& key, double lo = -1e300, double hi = 1e300) {
        const json* v = get(key);
        if (!v) return std::nullopt;
        if (!v->is_number()) fail("'" + key + "' must be a number, found " + std::string(v->type_name()));
        const double d = v->get<double>();
        if (!(d >= lo && d <= hi)) fail("'" + key + "' = " + v->dump() + " is out of range");
        return d;
    }
    std::optional<std::int64_t> integer(const std::string& key, std::int64_t lo = 0) {
        const json* v = get(key);
        if (!v) return std::nullopt;
        if (!v->is_number_integer() && !v->is_number_unsigned())
            fail("'" + key + "' must be a whole number, found " + v->dump());
        const auto i = v->get<std::int64_t>();
        if (i < lo) fail("'" + key + "' must be >= " + std::to_string(lo));
        return i;
    }
    std::optional<std::string> string(const std::string& key) {
        const json* v = get(key);
        if (!v) return std::nullopt;
        if (!v->is_string()) fail("'" + key + "' must be a string, found " + std::string(v->type_name()));
        return v->get<std::string>();
    }
    std::vector<std::string> strings(const std::string& key) {
        const json* v = get(key);
        std::vector<std::string> out;
        if (!v) return out;
        if (v->is_string()) {  // "A,B,C" as on the command line
            std::string s = v->get<std::string>();
            size_t p = 0;
            while (p <= s.size()) {
                const size_t q = std::min(s.find(',', p), s.size());
                if (q > p) out.push_back(s.substr(p, q - p));
                p = q + 1;
            }
            return out;
        }
        if (!v->is_array()) fail("'" + key + "' must be a list of marker names");
        for (const auto& e : *v) {
            if (!e.is_string()) fail("'" + key + "' must be a list of marker names");
            out.push_back(e.get<std::string>());
        }
        return out;
    }
    void done() const {
        for (auto it = j_.begin(); it != j_.end(); ++it)
            if (!seen_.count(it.key())) fail("unknown key '" + it.key() + "'");
    }
    const std::string& where() const { return where_; }

private:
    const json& j_;
    std::string where_;
    fs::path file_;
    std::set<std::string> seen_;
};

// A case's own keys win over the defaults; objects merge key by key. Unlike a JSON merge
// patch, null is kept: it is how a case leaves a golden out.
void merge_into(json& target, const json& patch) {
    for (auto it = patch.begin(); it != patch.end(); ++it) {
        if (it->is_object() && target.contains(it.key()) && target[it.key()].is_object())
            merge_into(target[it.key()], *it);
        else
            target[it.key()] = *it;
    }
}

fs::path resolve(const fs::path& base, const std::string& p) {
    const fs::path q(p);
    return q.is_absolute() ? q : (base / q).lexically_normal();
}

}  // namespace

json default_tolerances() {
    return {{"marker_rms_mm", 0.01}, {"marker_max_mm", 0.05}, {"mesh_rms_mm", 0.01}, {"mesh_max_mm", 0.05},
            {"dropped", 0},          {"predicted", 0},        {"rejected", 0},       {"frames", 0}};
}

Case parse_case(const json& j, const fs::path& base, const std::string& where, const fs::path& suite_file) {
    const fs::path file = suite_file.empty() ? base : suite_file;
    Keys k(j, where, file);
    Case c;
    c.json = j;
    const auto name = k.string("name");
    if (!name || name->empty()) k.fail("a case needs a 'name'");
    c.name = *name;
    // The name is a folder under the suite's output folder (SUITE.out/NAME, removed when the
    // case passes) and a file name in the goldens folder: "..", "." or a path would put them
    // somewhere else.
    bool plain = c.name != "." && c.name != "..";
    for (unsigned char ch : c.name)
        plain = plain && ch != '/' && ch != '\\' && ch >= 0x20 && ch != 0x7f;
    if (!plain)
        k.fail("case name " + json(c.name).dump(-1, ' ', false, json::error_handler_t::replace) +
               " must be a plain name (no '/' or '\\', not '.' or '..', no control characters)");
    Keys kc(j, where + " (" + c.name + ")", file);
    const auto source = kc.string("source");
    if (!source) kc.fail("a case needs a 'source' (.mfl, .c3d or .trc)");
    c.source = resolve(base, *source);
    kc.get("name");
    if (auto f = kc.string("frames")) {
        try {
            c.frames = replay::parse_frame_range(*f, "'frames'");
        } catch (const UsageError& e) {
            kc.fail(e.what());
        }
    }

    // Pipeline settings: the names follow `mofrag clean` and the view options.
    live::EngineOptions& e = c.engine;
    if (const json* p = kc.get("pipeline")) {
        Keys kp(*p, kc.where() + " pipeline", file);
        auto& po = e.pipeline;
        po.filter = kp.boolean("filter", po.filter);
        if (auto m = kp.string("model")) {
            if (*m == "cv") po.kalman.model = clean::MotionModel::ConstantVelocity;
            else if (*m == "ca") po.kalman.model = clean::MotionModel::ConstantAcceleration;
            else kp.fail("'model' must be \"cv\" or \"ca\", found \"" + *m + "\"");
        }
        if (auto v = kp.number("measurement_sigma_mm", 1e-6, 1e3)) po.kalman.measurement_sigma_mm = *v;
        if (auto v = kp.number("process_noise", 1e-9, 1e12)) po.kalman.process_noise = *v;
        if (auto v = kp.number("gate_sigmas", 0, 1e3)) po.kalman.gate_sigmas = *v;
        if (!kp.boolean("gating", true)) po.kalman.gate_sigmas = 0;
        if (auto v = kp.integer("max_predict_frames")) po.kalman.max_predict_frames = static_cast<int>(*v);
        if (!kp.boolean("fill", true)) po.kalman.max_predict_frames = 0;
        if (auto v = kp.integer("fixed_lag_frames")) po.kalman.fixed_lag_frames = static_cast<int>(*v);
        po.stabilize = kp.boolean("stabilise", po.stabilize);
        if (auto v = kp.number("max_rms_mm", 0, 1e6)) po.rigid.max_rms_mm = *v;
        if (auto v = kp.integer("auto_stable_count")) po.auto_stable_count = static_cast<int>(*v);
        if (auto v = kp.integer("auto_stable_frames", 1)) po.auto_stable_frames = static_cast<int>(*v);
        if (auto v = kp.string("layout")) c.groups = resolve(base, *v);
        c.jig = kp.strings("jig");
        c.stable = kp.strings("stable");
        kp.done();
    }
    if (auto m = kc.string("method")) {
        auto mm = deform::method_from_name(*m);
        if (!mm) kc.fail("'method' must be bids, rbf or linear, found \"" + *m + "\"");
        e.method = *mm;
    }
    e.deform.threads = 1;  // cases run side by side (-j); one thread each, as a monitor does
    std::string why;
    if (!e.valid(&why)) kc.fail(why);

    if (const json* f = kc.get("face")) {
        if (f->is_string()) {
            c.face.rig = f->get<std::string>();
        } else {
            Keys kf(*f, kc.where() + " face", file);
            if (auto r = kf.string("rig")) c.face.rig = *r;
            if (auto m = kf.string("mesh")) c.face.mesh = resolve(base, *m);
            if (auto l = kf.string("layout")) c.face.layout = resolve(base, *l);
            if (auto b = kf.string("binding")) c.face.binding = resolve(base, *b);
            kf.done();
            if (c.face.binding && (c.face.mesh || c.face.layout || c.face.rig != "none"))
                kf.fail("a 'binding' is the whole face: no 'rig', 'mesh' or 'layout' with it");
            if (c.face.mesh && !c.face.layout) kf.fail("a 'mesh' needs its 'layout'");
            if (c.face.mesh && c.face.rig == "none") c.face.rig = "procedural";  // load_face's default
        }
        if (c.face.rig != "none" && c.face.rig != "procedural" && !c.face.mesh)
            c.face.rig = resolve(base, c.face.rig).string();  // a rig folder
    }

    if (const json* f = kc.get("faults")) {
        Keys kf(*f, kc.where() + " faults", file);
        if (auto v = kf.number("drop", 0, 0.999)) c.faults.drop_probability = *v;
        if (auto v = kf.number("jitter_ms", 0, 10000)) c.faults.jitter_ms = *v;
        if (auto v = kf.number("disconnect_every_s", 0, 1e6)) c.faults.disconnect_every_s = *v;
        if (auto v = kf.integer("seed")) c.faults.seed = static_cast<std::uint64_t>(*v);
        kf.done();
    }

    // Goldens default to goldens/NAME.* beside the suite; null leaves one out.
    c.goldens.markers = base / "goldens" / (c.name + ".markers.c3d");
    c.goldens.mesh = c.face.any() ? base / "goldens" / (c.name + ".face.pc2") : fs::path();
    c.goldens.stats = base / "goldens" / (c.name + ".stats.json");
    if (kc.has("goldens")) {
        const json& g = j.at("goldens");
        kc.get("goldens");
        if (g.is_null()) {
            c.goldens = {};
        } else {
            Keys kg(g, kc.where() + " goldens", file);
            auto one = [&](const char* key, fs::path& out) {
                if (!kg.has(key)) return;
                const json* v = kg.get(key);
                if (!v) out.clear();
                else if (v->is_string()) out = resolve(base, v->get<std::string>());
                else kg.fail(std::string("'") + key + "' must be a path or null");
            };
            one("markers", c.goldens.markers);
            one("mesh", c.goldens.mesh);
            one("stats", c.goldens.stats);
            kg.done();
        }
    }
    if (!c.face.any()) c.goldens.mesh.clear();

    if (const json* t = kc.get("tolerances")) {
        Keys kt(*t, kc.where() + " tolerances", file);
        Tolerances& o = c.tolerances;
        o.marker_rms_mm = kt.number("marker_rms_mm", 0);
        o.marker_max_mm = kt.number("marker_max_mm", 0);
        o.mesh_rms_mm = kt.number("mesh_rms_mm", 0);
        o.mesh_max_mm = kt.number("mesh_max_mm", 0);
        o.dropped = kt.integer("dropped");
        o.predicted = kt.integer("predicted");
        o.rejected = kt.integer("rejected");
        o.frames = kt.integer("frames");
        o.latency_p99_ms = kt.number("latency_p99_ms", 0);
        kt.done();
    }
    kc.done();
    return c;
}

Suite read_suite(const fs::path& path) {
    const json j = replay::read_json_file(path);
    if (!j.is_object()) throw FormatError(path, "a suite is a JSON object with 'cases'");
    Suite s;
    s.path = fs::absolute(path).lexically_normal();
    const fs::path base = s.path.parent_path();
    json defaults = json::object();
    for (auto it = j.begin(); it != j.end(); ++it) {
        if (it.key() == "version") {
            if (!it->is_number_integer() || it->get<int>() != 1)
                throw FormatError(path, "'version' must be 1, found " + it->dump());
        } else if (it.key() == "defaults") {
            if (!it->is_object()) throw FormatError(path, "'defaults' must be an object");
            defaults = *it;
        } else if (it.key() != "cases") {
            throw FormatError(path, "unknown key '" + it.key() + "' (expected version, defaults, cases)");
        }
    }
    if (!j.contains("cases") || !j["cases"].is_array() || j["cases"].empty())
        throw FormatError(path, "a suite needs 'cases': a non-empty list");
    std::set<std::string> names;
    int i = 0;
    for (const auto& cj : j["cases"]) {
        const std::string where = "case " + std::to_string(i++);
        if (!cj.is_object()) throw FormatError(path, where + ": expected an object");
        json merged = defaults;
        merge_into(merged, cj);
        Case c = parse_case(merged, base, where, path);
        if (!names.insert(c.name).second) throw FormatError(path, where + ": a second case named '" + c.name + "'");
        s.cases.push_back(std::move(c));
    }
    return s;
}

}  // namespace mofrag::check
