#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <sstream>
#include <sys/wait.h>
#include <thread>
#include <unistd.h>

#include "app/commands.h"
#include "app/view_adapter_render.h"
#include "capture/vicon_server.h"
#include "core/error.h"
#include "replay/take_io.h"
#include "sim/grammar.h"

namespace mofrag::app {

namespace fs = std::filesystem;

namespace {

struct DemoArgs {
    std::string out = "out";
    std::string sentence;
    double feed_seconds = 3;
    std::string size = "1280x720";
    bool json = false;
};

// Status of one step, as printed and in the JSON summary.
struct Step {
    explicit Step(std::string n) : name(std::move(n)) {}
    std::string name;
    std::string status = "ok";  // ok | cached | skipped | failed
    std::string detail;
    double seconds = 0;
};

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
    for (const auto& a : args) cmd += " " + shell_quote(a);
    cmd += " > " + shell_quote(log.string()) + " 2>&1";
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

int run_demo(const DemoArgs& a) {
    const auto t_all = std::chrono::steady_clock::now();
    const fs::path out = a.out;
    const fs::path corpus = out / "corpus";
    const fs::path synth_dir = out / "synth";
    const fs::path video = out / "demo.mp4";
    const fs::path logs = out / "logs";
    fs::create_directories(logs);
    std::vector<Step> steps;
    nlohmann::json extra;
    auto timed = [&](Step& st, const std::function<void(Step&)>& body) {
        const auto t0 = std::chrono::steady_clock::now();
        try {
            body(st);
        } catch (const std::exception& e) {
            st.status = "failed";
            st.detail = e.what();
        }
        st.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        std::fprintf(stderr, "demo: %-8s %-7s %6.1f s  %s\n", st.name.c_str(), st.status.c_str(), st.seconds,
                     st.detail.c_str());
        steps.push_back(st);
    };
    auto ok = [&](const std::string& name) {
        for (const auto& s : steps)
            if (s.name == name) return s.status == "ok" || s.status == "cached";
        return false;
    };

    Step corpus_step("corpus");
    timed(corpus_step, [&](Step& st) {
        if (fs::exists(corpus / "manifest.json")) {
            st.status = "cached";
            st.detail = corpus.string();
            return;
        }
        std::string last;
        if (!supports("simulate", {"--out"}, &st.detail)) {
            st.status = "skipped";
            return;
        }
        int rc = run_self({"simulate", "--out", corpus.string()}, logs / "simulate.log", &last);
        if (rc != 0) {
            st.status = unavailable(last) ? "skipped" : "failed";
            st.detail = last;
            return;
        }
        st.detail = corpus.string();
    });

    Step db_step("unit-db");
    timed(db_step, [&](Step& st) {
        if (!ok("corpus")) {
            st.status = "skipped";
            st.detail = "no corpus";
            return;
        }
        std::string last;
        if (!supports("corpus", {"build"}, &st.detail)) {
            st.status = "skipped";
            return;
        }
        int rc = run_self({"corpus", "build", corpus.string()}, logs / "corpus_build.log", &last);
        if (rc != 0) {
            st.status = unavailable(last) ? "skipped" : "failed";
            st.detail = last;
            return;
        }
        st.detail = last;
    });

    std::string sentence = a.sentence;
    Step synth_step("synth");
    timed(synth_step, [&](Step& st) {
        if (!ok("unit-db")) {
            st.status = "skipped";
            st.detail = "no unit database";
            return;
        }
        if (!supports("synth", {"--corpus", "--out"}, &st.detail)) {
            st.status = "skipped";
            return;
        }
        if (sentence.empty()) {
            const std::string preferred = "the time is now almost twenty five past seven in the afternoon";
            if (!corpus_contains(corpus, preferred)) {
                sentence = preferred;
            } else {
                for (const auto& s : sim::grammar_sentences())
                    if (!corpus_contains(corpus, s)) {
                        sentence = s;
                        break;
                    }
            }
        }
        extra["sentence"] = sentence;
        fs::remove_all(synth_dir);
        std::string last;
        int rc = run_self({"synth", sentence, "--corpus", corpus.string(), "--out", synth_dir.string()},
                          logs / "synth.log", &last);
        if (rc != 0) {
            st.status = unavailable(last) ? "skipped" : "failed";
            st.detail = last;
            return;
        }
        st.detail = "\"" + sentence + "\" -> " + synth_dir.string();
    });

    Step render_step("render");
    timed(render_step, [&](Step& st) {
        fs::path input;
        if (ok("synth")) {
            input = synth_dir;
        } else if (ok("corpus")) {
            input = first_take(corpus);  // shown for what it is: a corpus take, not a synthesis
            st.detail = "synthesis unavailable; rendering corpus take " + input.filename().string() + ": ";
        } else {
            st.status = "skipped";
            st.detail = "nothing to render (no corpus)";
            return;
        }
        ViewInput in = load_view_input(input);
        std::string note;
        auto face = face_for(in.take.layout, "procedural", std::nullopt, std::nullopt, deform::Method::Bids, &note);
        RenderJob job;
        job.main = &in;
        job.main_face = face.get();
        job.out = video;
        std::sscanf(a.size.c_str(), "%dx%d", &job.width, &job.height);
        RenderSummary s = render_video(job);
        st.detail += video.string() + " (" + std::to_string(s.frames) + " frames, " +
                     (s.audio ? "with audio" : "no audio") + (face ? "" : ", markers only: " + note) + ")";
        extra["video"] = video.string();
        extra["video_frames"] = s.frames;
        extra["video_s"] = s.duration_s;
        extra["audio_s"] = s.audio_s;
    });

    Step feed_step("feed");
    timed(feed_step, [&](Step& st) {
        if (!ok("corpus")) {
            st.status = "skipped";
            st.detail = "no corpus take to serve";
            return;
        }
        Take take = replay::read_take(first_take(corpus));
        capture::ServerOptions so;
        so.port = 0;
        so.loop = true;
        so.log = [](const std::string&) {};
        capture::ViconServer server(capture::take_script(take, "face"), so);
        server.start();
        FeedRunner::Options fo;
        fo.port = server.port();
        std::int64_t states = 0;
        FeedRunner runner(fo, [&states](std::shared_ptr<const viewer::ViewState>) { ++states; });
        runner.start();
        std::this_thread::sleep_for(std::chrono::duration<double>(a.feed_seconds));
        runner.stop();
        server.stop();
        auto lat = runner.latencies_ms();
        if (lat.empty()) throw Error("no frames arrived over the loopback feed");
        std::sort(lat.begin(), lat.end());
        auto pct = [&](double p) { return lat[static_cast<size_t>(p * static_cast<double>(lat.size() - 1))]; };
        double mean = 0;
        for (double l : lat) mean += l;
        mean /= static_cast<double>(lat.size());
        char buf[256];
        std::snprintf(buf, sizeof buf,
                      "%lld frames through the pipeline at %.0f Hz; receive->face latency mean %.2f ms, median %.2f, "
                      "p95 %.2f, max %.2f",
                      static_cast<long long>(runner.frames_processed()), take.rate_hz, mean, pct(0.5), pct(0.95),
                      lat.back());
        st.detail = buf;
        extra["feed_frames"] = runner.frames_processed();
        extra["latency_ms"] = {{"mean", mean}, {"median", pct(0.5)}, {"p95", pct(0.95)}, {"max", lat.back()}};
    });

    const double total = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_all).count();
    bool any_failed = false;
    for (const auto& s : steps) any_failed = any_failed || s.status == "failed";
    if (a.json) {
        nlohmann::json j = extra;
        j["out"] = out.string();
        j["seconds"] = total;
        j["steps"] = nlohmann::json::array();
        for (const auto& s : steps)
            j["steps"].push_back({{"name", s.name}, {"status", s.status}, {"detail", s.detail}, {"seconds", s.seconds}});
        std::cout << j.dump(2) << '\n';
    } else {
        std::printf("mofrag demo: %.1f s total, everything under %s (logs in %s)\n", total, out.string().c_str(),
                    logs.string().c_str());
        for (const auto& s : steps)
            std::printf("  %-8s %-7s %6.1f s  %s\n", s.name.c_str(), s.status.c_str(), s.seconds, s.detail.c_str());
    }
    return any_failed ? 1 : 0;
}

}  // namespace

void add_demo_command(CLI::App& app, Run& run) {
    auto a = std::make_shared<DemoArgs>();
    auto* sub = app.add_subcommand("demo", "Run the end-to-end demonstration on the built-in data");
    sub->add_option("--out", a->out, "Output and cache folder (corpus, synthesis, demo.mp4, logs)")->capture_default_str();
    sub->add_option("--sentence", a->sentence, "Sentence to synthesise (default: one the corpus does not contain)");
    sub->add_option("--feed-seconds", a->feed_seconds, "How long to run the loopback feed")->capture_default_str();
    sub->add_option("--size", a->size, "Video size WIDTHxHEIGHT")->capture_default_str();
    sub->add_flag("--json", a->json, "Print the summary as JSON");
    sub->callback([&run, a] { run = [a] { return run_demo(*a); }; });
}

}  // namespace mofrag::app
