#include "live/demo.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <sys/wait.h>

#include "core/error.h"
#include "live/faces.h"
#include "live/loopback.h"
#include "replay/take_io.h"
#include "sim/grammar.h"

namespace mofrag::live {

namespace fs = std::filesystem;

bool DemoReport::failed() const {
    return std::any_of(steps.begin(), steps.end(), [](const DemoStep& s) { return s.status == "failed"; });
}

namespace {


std::string shell_quote(const std::string& s) {
    std::string q = "'";
    for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
    return q + "'";
}

fs::path self_exe() {
    std::error_code ec;
    fs::path p = fs::read_symlink("/proc/self/exe", ec);
    return ec ? fs::path("mofrag") : p;
}

// Runs another mofrag subcommand as a child (its own log file): the demo exercises exactly
// the commands a user would type. Returns the exit code; the log's last line in *last.
int run_self(const std::vector<std::string>& args, const fs::path& log, std::string* last) {
    std::string cmd = shell_quote(self_exe().string());
    // Appended piecewise: operator+ chains trip GCC 12 -Wstringop-overflow false positives.
    for (const auto& a : args) cmd.append(" ").append(shell_quote(a));
    cmd.append(" > ").append(shell_quote(log.string())).append(" 2>&1");
    int rc = std::system(cmd.c_str());
    int code = WIFEXITED(rc) ? WEXITSTATUS(rc) : 128;
    std::ifstream in(log);
    std::string line, prev;
    while (std::getline(in, line))
        if (!line.empty()) prev = line;
    if (last) *last = prev;
    return code;
}

// True if `mofrag SUB --help` mentions every token (an option or nested subcommand the demo
// uses): a subcommand that has not landed in this build yet has none of them.
bool supports(const std::string& sub, const std::vector<std::string>& tokens, std::string* why) {
    std::string cmd = shell_quote(self_exe().string()) + " " + sub + " --help 2>&1";
    FILE* p = ::popen(cmd.c_str(), "r");
    std::string help;
    if (p) {
        char buf[4096];
        size_t n;
        while ((n = std::fread(buf, 1, sizeof buf, p)) > 0) help.append(buf, n);
        ::pclose(p);
    }
    for (const auto& t : tokens)
        if (help.find(t) == std::string::npos) {
            if (why) *why = "'mofrag " + sub + "' is not available in this build yet (no " + t + ")";
            return false;
        }
    return true;
}

bool unavailable(const std::string& message) { return message.find("not available in this build") != std::string::npos; }

std::string read_text(const fs::path& p) {
    std::ifstream in(p);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
}

// Sentences the corpus was recorded with, from its TextGrid word tiers being awkward to
// parse here: the manifest lists the prompts, so a plain text search is enough.
bool corpus_contains(const fs::path& corpus, const std::string& sentence) {
    std::string manifest = read_text(corpus / "manifest.json");
    return manifest.find("\"" + sentence + "\"") != std::string::npos;
}

fs::path first_take(const fs::path& corpus) {
    std::vector<fs::path> takes;
    for (const auto& e : fs::directory_iterator(corpus))
        if (e.is_regular_file() && e.path().extension() == ".c3d") takes.push_back(e.path());
    std::sort(takes.begin(), takes.end());
    if (takes.empty()) throw Error(corpus.string() + ": no takes in the corpus");
    return takes.front();
}

// What the steps share: the folders, the sentence chosen, the JSON extras, the results so far.
struct Demo {
    const DemoOptions& args;
    fs::path out, corpus, synth_dir, video, logs;
    std::string sentence;
    nlohmann::json extra = nlohmann::json::object();
    std::vector<DemoStep> steps;
    bool ok(const std::string& name) const {
        for (const auto& s : steps)
            if (s.name == name) return s.status == "ok" || s.status == "cached";
        return false;
    }
};

// Runs `mofrag ARGS` as a step (skipped when this build lacks the subcommand).
void self_step(DemoStep& st, const std::string& sub, const std::vector<std::string>& tokens,
               const std::vector<std::string>& args, const fs::path& log) {
    if (!supports(sub, tokens, &st.detail)) {
        st.status = "skipped";
        return;
    }
    std::string last;
    const int rc = run_self(args, log, &last);
    st.detail = last;
    if (rc != 0) st.status = unavailable(last) ? "skipped" : "failed";
}

void corpus_step(Demo& d, DemoStep& st) {
    if (fs::exists(d.corpus / "manifest.json")) {
        st.status = "cached";
        st.detail = d.corpus.string();
        return;
    }
    self_step(st, "simulate", {"--out"}, {"simulate", "--out", d.corpus.string()}, d.logs / "simulate.log");
    if (st.status == "ok") st.detail = d.corpus.string();
}

void database_step(Demo& d, DemoStep& st) {
    if (!d.ok("corpus")) {
        st.status = "skipped";
        st.detail = "no corpus";
        return;
    }
    self_step(st, "corpus", {"build"}, {"corpus", "build", d.corpus.string()}, d.logs / "corpus_build.log");
}

// A sentence of the grammar the corpus was not recorded with (the demo's point).
std::string unseen_sentence(const fs::path& corpus) {
    const std::string preferred = "the time is now almost twenty five past seven in the afternoon";
    if (!corpus_contains(corpus, preferred)) return preferred;
    for (const auto& s : sim::grammar_sentences())
        if (!corpus_contains(corpus, s)) return s;
    return preferred;
}

void synth_step(Demo& d, DemoStep& st) {
    if (!d.ok("unit-db")) {
        st.status = "skipped";
        st.detail = "no unit database";
        return;
    }
    if (d.sentence.empty()) d.sentence = unseen_sentence(d.corpus);
    d.extra["sentence"] = d.sentence;
    fs::remove_all(d.synth_dir);
    self_step(st, "synth", {"--corpus", "--out"},
              {"synth", d.sentence, "--corpus", d.corpus.string(), "--out", d.synth_dir.string()},
              d.logs / "synth.log");
    if (st.status == "ok") st.detail = "\"" + d.sentence + "\" -> " + d.synth_dir.string();
}

void feed_step(Demo& d, DemoStep& st) {
    if (!d.ok("corpus")) {
        st.status = "skipped";
        st.detail = "no corpus take to serve";
        return;
    }
    const Take take = replay::read_take(first_take(d.corpus));
    live::PlayerOptions po;
    po.face = live::load_face("procedural", std::nullopt, std::nullopt, d.args.binding);
    const live::LoopbackReport r = live::run_loopback(take, po, d.args.feed_seconds);
    const live::LatencySummary& lat = r.published;
    char buf[256];
    std::snprintf(buf, sizeof buf,
                  "%lld frames through the pipeline at %.0f Hz; receive->face latency mean %.2f ms, median %.2f, "
                  "p99 %.2f, max %.2f",
                  static_cast<long long>(r.run.frames), take.rate_hz, lat.mean_ms, lat.p50_ms, lat.p99_ms, lat.max_ms);
    st.detail = buf;
    d.extra["feed_frames"] = r.run.frames;
    d.extra["latency_ms"] = {{"mean", lat.mean_ms}, {"median", lat.p50_ms}, {"p99", lat.p99_ms}, {"max", lat.max_ms}};
    d.extra["run"] = live::to_json(r.run);
}

void render_step(Demo& d, DemoStep& st, const DemoRender& render) {
    RenderRequest r;
    r.binding = d.args.binding;
    if (d.ok("synth")) {
        r.input = d.synth_dir;
    } else if (d.ok("corpus")) {
        r.input = first_take(d.corpus);  // shown for what it is: a corpus take, not a synthesis
        st.detail = "synthesis unavailable; rendering corpus take " + r.input.filename().string() + ": ";
    } else {
        st.status = "skipped";
        st.detail = "nothing to render (no corpus)";
        return;
    }
    st.detail += render(r, d.video, d.extra);
}

}  // namespace

DemoReport run_demo(const DemoOptions& o, const DemoRender& render, const std::function<void(const DemoStep&)>& progress) {
    const auto t_all = std::chrono::steady_clock::now();
    Demo d{o, o.out, o.out / "corpus", o.out / "synth", o.out / "demo.mp4", o.out / "logs", o.sentence,
           nlohmann::json::object(), {}};
    fs::create_directories(d.logs);
    const std::vector<std::pair<std::string, std::function<void(Demo&, DemoStep&)>>> plan = {
        {"corpus", corpus_step}, {"unit-db", database_step}, {"synth", synth_step},
        {"render", [&render](Demo& dd, DemoStep& st) { render_step(dd, st, render); }}, {"feed", feed_step}};
    for (const auto& [name, body] : plan) {
        DemoStep st(name);
        const auto t0 = std::chrono::steady_clock::now();
        try {
            body(d, st);
        } catch (const std::exception& e) {
            st.status = "failed";
            st.detail = e.what();
        }
        st.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        if (progress) progress(st);
        d.steps.push_back(st);
    }
    DemoReport r;
    r.steps = std::move(d.steps);
    r.extra = std::move(d.extra);
    r.logs = d.logs;
    r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_all).count();
    return r;
}

}  // namespace mofrag::live
