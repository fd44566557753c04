#include "check/check.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <mutex>
#include <set>
#include <sstream>
#include <thread>

#include "core/error.h"

namespace fs = std::filesystem;

namespace mofrag::check {

namespace {

using json = nlohmann::json;

void copy_golden(const fs::path& from, const fs::path& to) {
    std::error_code ec;
    if (to.has_parent_path()) fs::create_directories(to.parent_path(), ec);
    fs::copy_file(from, to, fs::copy_options::overwrite_existing, ec);
    if (ec) throw IoError(to, "cannot write the golden: " + ec.message());
}

// Removes a passing case's output folder ROOT/NAME, and nothing outside ROOT: the folder must
// be one plain name below it (read_suite already insists on that), and a symlink there is
// removed itself, not what it points to (remove_all does not follow the links below it either).
void remove_case_outputs(const fs::path& root, const std::string& name) {
    const fs::path dir = root / name;
    const fs::path rel = dir.lexically_normal().lexically_relative(root.lexically_normal());
    if (rel.empty() || rel.has_parent_path() || rel == "." || rel == "..") return;
    std::error_code ec;
    const fs::file_status st = fs::symlink_status(dir, ec);
    if (ec || !fs::exists(st)) return;
    if (fs::is_symlink(st)) fs::remove(dir, ec);
    else fs::remove_all(dir, ec);
}

CaseResult run_one(const Case& c, const CheckOptions& o, const fs::path& root) {
    CaseResult r;
    r.name = c.name;
    const auto t0 = std::chrono::steady_clock::now();
    try {
        const CaseOutputs out = run_case(c, o.speed, root / c.name);
        if (o.update) {
            r.outputs = out;
            r.seconds = out.seconds;
            if (!c.goldens.mesh.empty() && out.mesh.empty())
                throw Error("the case has a face, but it was not driven" +
                            (out.face_note.empty() ? std::string() : ": " + out.face_note));
            if (!c.goldens.markers.empty()) copy_golden(out.markers, c.goldens.markers);
            if (!c.goldens.mesh.empty()) copy_golden(out.mesh, c.goldens.mesh);
            if (!c.goldens.stats.empty()) copy_golden(out.stats, c.goldens.stats);
            r.verdict = "updated";
        } else {
            r = compare_case(c, out);
        }
    } catch (const std::exception& e) {
        r.verdict = "error";
        r.error = e.what();
    }
    r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (!o.keep && !r.failed()) {
        remove_case_outputs(root, c.name);
        r.outputs.dir.clear();
    }
    return r;
}

std::string xml_escape(const std::string& s) {
    std::string o;
    o.reserve(s.size());
    for (unsigned char ch : s) {
        switch (ch) {
            case '&': o += "&amp;"; break;
            case '<': o += "&lt;"; break;
            case '>': o += "&gt;"; break;
            case '"': o += "&quot;"; break;
            case '\'': o += "&apos;"; break;
            case '\n': o += "&#10;"; break;
            case '\t': o += "&#9;"; break;
            default:
                if (ch < 0x20) o += ' ';  // not allowed in XML 1.0
                else o += static_cast<char>(ch);
        }
    }
    return o;
}

std::string seconds_text(double s) {
    char b[32];
    std::snprintf(b, sizeof b, "%.3f", s);
    return b;
}

std::string summary_line(const CaseResult& c) {
    if (c.verdict == "error") return c.error;
    std::string m;
    for (size_t i = 0; i < c.failures.size(); ++i) m += (i ? "; " : "") + c.failures[i];
    return m;
}

}  // namespace

bool CheckOptions::valid(std::string* why) const {
    auto bad = [why](const char* m) {
        if (why) *why = m;
        return false;
    };
    if (jobs < 1 || jobs > 256) return bad("-j must be in 1..256");
    if (render_failures && !render) return bad("--render-failures needs a renderer");
    if (render_failures && update) return bad("--render-failures and --update do not go together");
    return true;
}

int SuiteReport::passed() const {
    return static_cast<int>(std::count_if(cases.begin(), cases.end(), [](const CaseResult& c) { return !c.failed(); }));
}
int SuiteReport::failed() const { return static_cast<int>(cases.size()) - passed(); }

fs::path default_output_dir(const fs::path& suite) {
    const fs::path a = fs::absolute(suite);
    return a.parent_path() / (a.stem().string() + ".out");
}

SuiteReport run_suite(const Suite& suite, const CheckOptions& options,
                      const std::function<void(const CaseResult&, int, int)>& progress) {
    std::string why;
    if (!options.valid(&why)) throw UsageError(why);
    const auto t0 = std::chrono::steady_clock::now();
    const fs::path root = options.keep ? fs::absolute(*options.keep) : default_output_dir(suite.path);
    SuiteReport rep;
    rep.suite = suite.path;
    rep.speed = options.speed == Speed::Max ? "max" : "realtime";
    const int n = static_cast<int>(suite.cases.size());
    rep.cases.resize(static_cast<size_t>(n));
    std::atomic<int> next{0};
    std::mutex m;
    int done = 0;
    auto worker = [&] {
        for (;;) {
            const int i = next.fetch_add(1);
            if (i >= n) return;
            const Case& c = suite.cases[static_cast<size_t>(i)];
            if (progress) {
                CaseResult running;
                running.name = c.name;
                running.verdict = "running";
                std::lock_guard lock(m);
                progress(running, done, n);
            }
            CaseResult r = run_one(c, options, root);
            std::lock_guard lock(m);
            ++done;
            if (progress) progress(r, done, n);
            rep.cases[static_cast<size_t>(i)] = std::move(r);
        }
    };
    const int jobs = std::min(options.jobs, std::max(n, 1));
    std::vector<std::thread> pool;
    for (int j = 1; j < jobs; ++j) pool.emplace_back(worker);
    worker();
    for (auto& t : pool) t.join();

    // Videos one after the other: one OpenGL context at a time.
    if (options.render_failures) {
        std::error_code ec;
        fs::create_directories(*options.render_failures, ec);
        for (size_t i = 0; i < rep.cases.size(); ++i) {
            CaseResult& r = rep.cases[i];
            const Case& c = suite.cases[i];
            if (r.verdict != "fail") continue;
            if (r.outputs.mesh.empty() || r.outputs.mesh_obj.empty()) {
                r.video = "no video: the case drives no face";
                continue;
            }
            if (c.goldens.mesh.empty() || !fs::exists(c.goldens.mesh)) {
                r.video = "no video: no golden face";
                continue;
            }
            FailureVideo v;
            v.case_name = c.name;
            v.output_pc2 = r.outputs.mesh;
            v.golden_pc2 = c.goldens.mesh;
            v.mesh_obj = r.outputs.mesh_obj;
            v.rate_hz = r.outputs.rate_hz > 0 ? r.outputs.rate_hz : 60;
            v.video = *options.render_failures / (c.name + ".mp4");
            try {
                r.video = options.render(v);
            } catch (const std::exception& e) {
                r.video = std::string("no video: ") + e.what();
            }
        }
    }
    if (!options.keep) {
        std::error_code ec;
        if (fs::is_directory(root, ec) && fs::is_empty(root, ec)) fs::remove(root, ec);
    }
    rep.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return rep;
}

std::string table(const SuiteReport& r) {
    size_t w = 4;
    for (const auto& c : r.cases) w = std::max(w, c.name.size());
    std::ostringstream s;
    char b[256];
    std::snprintf(b, sizeof b, "%-*s  %-7s  %7s  %7s  %7s  %-24s  %s\n", static_cast<int>(w), "case", "verdict", "time s",
                  "frames", "dropped", "worst marker RMS", "mesh max");
    s << b;
    for (const auto& c : r.cases) {
        std::string frames = "-", dropped = "-", marker = "-", mesh = "-";
        if (c.measured.contains("counts")) {
            frames = std::to_string(c.measured["counts"]["frames"].get<std::int64_t>());
            dropped = std::to_string(c.measured["counts"]["dropped"].get<std::int64_t>());
        } else if (c.verdict == "updated") {
            frames = std::to_string(c.outputs.report.frames);
            dropped = std::to_string(c.outputs.report.dropped);
        }
        if (c.measured.contains("markers") && c.measured["markers"].contains("worst_rms")) {
            const auto& wr = c.measured["markers"]["worst_rms"];
            const double v = wr["rms_mm"].get<double>();
            if (v > 0) std::snprintf(b, sizeof b, "%.3g mm %s", v, wr["marker"].get<std::string>().c_str());
            else std::snprintf(b, sizeof b, "0 mm");
            marker = b;
        }
        if (c.measured.contains("mesh")) {
            std::snprintf(b, sizeof b, "%.3g mm", c.measured["mesh"]["max_mm"].get<double>());
            mesh = b;
        }
        std::string verdict = c.verdict;
        std::transform(verdict.begin(), verdict.end(), verdict.begin(), [](unsigned char ch) { return std::toupper(ch); });
        std::snprintf(b, sizeof b, "%-*s  %-7s  %7.2f  %7s  %7s  %-24s  %s\n", static_cast<int>(w), c.name.c_str(),
                      verdict.c_str(), c.seconds, frames.c_str(), dropped.c_str(), marker.c_str(), mesh.c_str());
        s << b;
        if (c.verdict == "error") s << "    " << c.error << '\n';
        for (const auto& f : c.failures) s << "    " << f << '\n';
        if (c.failed() && !c.outputs.dir.empty()) s << "    outputs kept in " << c.outputs.dir.string() << '\n';
        if (!c.video.empty()) s << "    video: " << c.video << '\n';
    }
    std::snprintf(b, sizeof b, "%d passed, %d failed (%zu cases, %.1f s, --speed %s)\n", r.passed(), r.failed(),
                  r.cases.size(), r.seconds, r.speed.c_str());
    s << b;
    return s.str();
}

json to_json(const SuiteReport& r) {
    json cases = json::array();
    for (const auto& c : r.cases) {
        json j = {{"name", c.name}, {"verdict", c.verdict}, {"seconds", c.seconds}, {"failures", c.failures},
                  {"measured", c.measured}};
        if (!c.error.empty()) j["error"] = c.error;
        if (!c.outputs.dir.empty()) {
            j["outputs"] = {{"dir", c.outputs.dir.string()}, {"markers", c.outputs.markers.string()},
                            {"stats", c.outputs.stats.string()}};
            if (!c.outputs.mesh.empty()) j["outputs"]["mesh"] = c.outputs.mesh.string();
        }
        if (!c.video.empty()) j["video"] = c.video;
        cases.push_back(std::move(j));
    }
    return {{"suite", r.suite.string()}, {"speed", r.speed},     {"seconds", r.seconds},
            {"passed", r.passed()},      {"failed", r.failed()}, {"cases", cases}};
}

std::string junit_xml(const SuiteReport& r) {
    std::ostringstream s;
    int failures = 0, errors = 0;
    for (const auto& c : r.cases) {
        if (c.verdict == "fail") ++failures;
        if (c.verdict == "error") ++errors;
    }
    const std::string suite_name = r.suite.stem().string();
    s << "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n";
    s << "<testsuite name=\"" << xml_escape(suite_name) << "\" tests=\"" << r.cases.size() << "\" failures=\""
      << failures << "\" errors=\"" << errors << "\" time=\"" << seconds_text(r.seconds) << "\">\n";
    for (const auto& c : r.cases) {
        s << "  <testcase classname=\"" << xml_escape("mofrag.check." + suite_name) << "\" name=\""
          << xml_escape(c.name) << "\" time=\"" << seconds_text(c.seconds) << "\"";
        if (!c.failed()) {
            s << "/>\n";
            continue;
        }
        s << ">\n";
        const char* tag = c.verdict == "error" ? "error" : "failure";
        std::string body;
        if (c.verdict == "error") body = c.error + "\n";
        for (const auto& f : c.failures) body += f + "\n";
        if (!c.outputs.dir.empty()) body += "outputs kept in " + c.outputs.dir.string() + "\n";
        if (!c.video.empty()) body += "video: " + c.video + "\n";
        s << "    <" << tag << " message=\"" << xml_escape(summary_line(c)) << "\">" << xml_escape(body) << "</" << tag
          << ">\n";
        s << "  </testcase>\n";
    }
    s << "</testsuite>\n";
    return s.str();
}

json init_suite(const fs::path& dir, const fs::path& out, const std::optional<json>& face) {
    std::error_code ec;
    if (!fs::is_directory(dir, ec)) throw IoError(dir, "not a folder (expected takes and session logs)");
    std::vector<fs::path> inputs;
    for (const auto& e : fs::directory_iterator(dir, ec)) {
        if (!e.is_regular_file()) continue;
        std::string x = e.path().extension().string();
        std::transform(x.begin(), x.end(), x.begin(), [](unsigned char ch) { return std::tolower(ch); });
        if (x == ".c3d" || x == ".trc" || x == ".mfl") inputs.push_back(e.path());
    }
    if (ec) throw IoError(dir, "cannot list the folder: " + ec.message());
    if (inputs.empty()) throw UsageError(dir.string() + ": no take (.c3d, .trc) or session log (.mfl) in it");
    std::sort(inputs.begin(), inputs.end());
    const fs::path base = fs::absolute(out).parent_path();
    json cases = json::array();
    std::set<std::string> names;
    for (const auto& p : inputs) {
        std::string name = p.stem().string();
        if (!names.insert(name).second) {
            name += "_" + p.extension().string().substr(1);
            names.insert(name);
        }
        fs::path rel = fs::absolute(p).lexically_relative(base);
        if (rel.empty()) rel = fs::absolute(p);
        json c = {{"name", name}, {"source", rel.generic_string()}};
        if (face) c["face"] = *face;
        cases.push_back(std::move(c));
    }
    json suite = {{"version", 1},
                  {"defaults", {{"pipeline", {{"filter", true}, {"stabilise", true}}},
                                {"faults", {{"drop", 0}, {"seed", 1}}},
                                {"tolerances", default_tolerances()}}},
                  {"cases", cases}};
    if (base.has_relative_path()) fs::create_directories(base, ec);
    std::ofstream f(out);
    f << suite.dump(2) << '\n';
    if (!f) throw IoError(out, "cannot write the suite");
    return suite;
}

}  // namespace mofrag::check
