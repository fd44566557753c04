#include <nlohmann/json.hpp>

#include <cstdio>
#include <iostream>

#include "app/commands.h"
#include "core/error.h"
#include "live/demo.h"
#include "viewer/video.h"

namespace mofrag::app {

namespace {

struct DemoArgs {
    std::string out = "out", binding;
    std::string sentence;
    double feed_seconds = 3;
    std::string size = "1280x720";
    bool json = false;
};

int run_demo(const DemoArgs& a) {
    viewer::VideoJob job;
    if (std::sscanf(a.size.c_str(), "%dx%d", &job.width, &job.height) != 2) throw UsageError("--size must be WIDTHxHEIGHT");
    // The render step draws with the viewer's off-screen renderer, which the live path cannot see.
    auto render = [job](const live::RenderRequest& r, const std::filesystem::path& video, nlohmann::json& extra) mutable {
        live::RenderInputs in = live::prepare_render(r);
        job.main = in.main.get();
        job.audio = in.audio;
        job.audio_s = in.audio_s;
        job.out = video;
        const viewer::VideoSummary s = viewer::render_video(job);
        extra["video"] = video.string();
        extra["video_frames"] = s.frames;
        extra["video_s"] = s.duration_s;
        extra["audio_s"] = in.audio_s;
        return video.string() + " (" + std::to_string(s.frames) + " frames, " + (in.audio ? "with audio" : "no audio") +
               (in.note.empty() ? "" : ", markers only: " + in.note) + ")";
    };
    auto progress = [](const live::DemoStep& st) {
        std::fprintf(stderr, "demo: %-8s %-7s %6.1f s  %s\n", st.name.c_str(), st.status.c_str(), st.seconds,
                     st.detail.c_str());
    };
    live::DemoOptions o;
    o.out = a.out;
    o.sentence = a.sentence;
    o.feed_seconds = a.feed_seconds;
    if (!a.binding.empty()) o.binding = a.binding;
    const live::DemoReport r = live::run_demo(o, render, progress);
    if (a.json) {
        nlohmann::json j = r.extra;
        j["out"] = a.out;
        j["seconds"] = r.seconds;
        j["steps"] = nlohmann::json::array();
        for (const auto& s : r.steps)
            j["steps"].push_back({{"name", s.name}, {"status", s.status}, {"detail", s.detail}, {"seconds", s.seconds}});
        std::cout << j.dump(2, ' ', false, nlohmann::json::error_handler_t::replace) << '\n';
    } else {
        std::printf("mofrag demo: %.1f s total, everything under %s (logs in %s)\n", r.seconds, a.out.c_str(),
                    r.logs.string().c_str());
        for (const auto& s : r.steps)
            std::printf("  %-8s %-7s %6.1f s  %s\n", s.name.c_str(), s.status.c_str(), s.seconds, s.detail.c_str());
    }
    return r.failed() ? 1 : 0;
}

}  // namespace

void add_demo_command(CLI::App& app, Run& run) {
    auto a = std::make_shared<DemoArgs>();
    auto* sub = app.add_subcommand("demo", "Run the end-to-end demonstration on the built-in data");
    sub->add_option("--out", a->out, "Output and cache folder (corpus, synthesis, demo.mp4, logs)")->capture_default_str();
    sub->add_option("--sentence", a->sentence, "Sentence to synthesise (default: one the corpus does not contain)");
    sub->add_option("--feed-seconds", a->feed_seconds, "How long to run the loopback feed")->capture_default_str();
    sub->add_option("--binding", a->binding, "BINDING.json (`mofrag bind` on a corpus take) for the face instead of the rig");
    sub->add_option("--size", a->size, "Video size WIDTHxHEIGHT")->capture_default_str();
    sub->add_flag("--json", a->json, "Print the summary as JSON");
    sub->callback([&run, a] { run = [a] { return run_demo(*a); }; });
}

}  // namespace mofrag::app
