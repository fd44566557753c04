#include <nlohmann/json.hpp>

#include <cstdio>
#include <exception>
#include <iostream>
#include <limits>
#include <thread>

#include "app/commands.h"
#include "app/session_args.h"
#include "capture/vicon_client.h"
#include "core/error.h"
#include "core/clock.h"
#include "hardware/hid.h"
#include "hardware/reference_video.h"
#include "hardware/trigger.h"
#include "live/faces.h"
#include "live/player.h"
#include "live/puppet.h"
#include "app/output_json.h"
#include "live/sources.h"
#include "replay/json_file.h"
#include "replay/video_table.h"
#include "replay/wav.h"
#include "session/session.h"
#include "stream/outputs.h"
#include "viewer/audio_player.h"
#include "viewer/viewer.h"

namespace mofrag::app {

namespace {

struct ViewArgs {
    std::string input, feed, rig = "procedural", mesh, layout, binding, method = "bids", size = "1280x800";
    std::string screenshot, record_dir = ".", record, audio_device = "default", up_axis = "auto", video_table;
    std::int64_t after_frames = 30, record_after_frames = -1, exit_after_frames = -1, resize_after_frames = -1;
    static constexpr std::int64_t kNoSeek = std::numeric_limits<std::int64_t>::min();
    std::int64_t seek_frame = kNoSeek;
    bool no_audio = false, wireframe = false, show_surface = false, no_triangulation = false, json = false;
    bool no_video = false, start_paused = false;
    bool keep_open = false;
    SessionArgs session;  ///< --session DIR: a recording session on the feed, with its panel
    stream::OutputOptions out;  ///< --live-link / --osc: the feed solved onto --rig and sent on
    bool puppet() const { return !out.live_link.empty() || !out.osc.empty(); }
};

viewer::ViewerOptions viewer_options(const ViewArgs& a) {
    viewer::ViewerOptions vo;
    int w = 0, h = 0;
    char x = 0;
    if (std::sscanf(a.size.c_str(), "%d%c%d", &w, &x, &h) != 3 || (x != 'x' && x != 'X') || w < 64 || h < 64 ||
        w > 8192 || h > 8192)
        throw UsageError("--size must be WIDTHxHEIGHT with 64..8192 pixels, got '" + a.size + "'");
    vo.width = w;
    vo.height = h;
    vo.screenshot = a.screenshot;
    vo.screenshot_after_frames = a.after_frames;
    vo.record_after_frames = a.record_after_frames;
    vo.exit_after_frames = a.exit_after_frames;
    vo.resize_after_frames = a.resize_after_frames;
    vo.keep_open = a.keep_open;
    vo.render.wireframe = a.wireframe;
    vo.render.control_surface = a.show_surface;
    vo.render.triangulation = !a.no_triangulation;
    const auto up = viewer::up_axis_from_name(a.up_axis);
    if (!up) throw UsageError("--up-axis must be auto, y or z, got '" + a.up_axis + "'");
    vo.up_axis = *up;
    std::string why;
    if (!vo.valid(&why)) throw UsageError(why);
    return vo;
}

live::PlayerOptions player_options(const ViewArgs& a, const std::string& source) {
    live::PlayerOptions po;
    const auto method = deform::method_from_name(a.method);
    if (!method) throw UsageError("--method must be bids, rbf or linear");
    po.engine.method = *method;
    std::optional<std::filesystem::path> mesh, layout, binding;
    if (!a.mesh.empty()) mesh = a.mesh;
    if (!a.layout.empty()) layout = a.layout;
    if (!a.binding.empty()) binding = a.binding;
    // A puppet's face comes with its rig (live::load_puppet_rig), read once there.
    if (!a.puppet()) po.face = live::load_face(a.rig, mesh, layout, binding);
    po.face_source = a.binding;
    po.record_dir = a.record_dir;
    if (!a.record.empty()) po.record_path = a.record;
    po.source = source;
    return po;
}

// The one summary of a monitor session (take or feed), as JSON or a line.
void print_summary(const ViewArgs& a, const viewer::ViewerSummary& s, const live::Player& p, nlohmann::json extra) {
    const live::LatencySummary lat = p.publish_latency();
    // A recording that failed part-way kept what it wrote; say so, never silently.
    if (!p.record_error().empty()) std::fprintf(stderr, "mofrag: view: recording stopped: %s\n", p.record_error().c_str());
    if (p.frames_lost() > 0)
        std::fprintf(stderr, "mofrag: view: warning: %lld frames lost: the live path fell behind the feed (its queue was full)\n",
                     static_cast<long long>(p.frames_lost()));
    if (a.json) {
        nlohmann::json j{{"ui_frames", s.ui_frames}, {"states_seen", s.states_seen}, {"seconds", s.seconds},
                         {"ui_fps", s.ui_fps}, {"state_fps", s.state_fps}, {"gl_renderer", s.gl_renderer},
                         {"frames_processed", p.frames_processed()}, {"frames_lost", p.frames_lost()},
                         {"latency_mean_ms", lat.mean_ms},
                         {"latency_p50_ms", lat.p50_ms}, {"latency_p99_ms", lat.p99_ms},
                         {"build_ms", p.mean_build_ms()}, {"screenshot", s.screenshot_written ? a.screenshot : ""},
                         {"recorded", p.recorded_path()}, {"record_error", p.record_error()}, {"width", s.width}, {"height", s.height},
                         {"face", p.face_note().empty()}, {"run", live::to_json(p.report())},
                         {"ms_per_frame", {{"upload", s.upload_ms}, {"scene", s.scene_ms}, {"panels", s.panels_ms},
                                           {"swap", s.swap_ms}}}};
        j.update(extra);
        std::cout << j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace) << '\n';
        return;
    }
    std::printf("view: %lld UI frames in %.1f s (%.1f fps, %s), %lld frames through the pipeline, latency %.2f ms "
                "mean, %.2f p99\n",
                static_cast<long long>(s.ui_frames), s.seconds, s.ui_fps, s.gl_renderer.c_str(),
                static_cast<long long>(p.frames_processed()), lat.mean_ms, lat.p99_ms);
    if (p.frames_lost() > 0) std::printf("view: %lld frames lost to a full queue\n", static_cast<long long>(p.frames_lost()));
    if (s.screenshot_written) std::printf("screenshot: %s\n", a.screenshot.c_str());
    if (!p.recorded_path().empty()) std::printf("recorded: %s\n", p.recorded_path().c_str());
}

// The sound of a take, where a device opens (else silence, said once).
struct TakeAudio {
    std::unique_ptr<viewer::AudioPlayer> player;
    std::string line, error;
};
TakeAudio open_audio(const ViewArgs& a, const std::optional<std::filesystem::path>& wav) {
    TakeAudio t;
    if (!wav) return t;
    if (a.no_audio) {
        t.line = "audio off (--no-audio)";
        return t;
    }
    try {
        viewer::AudioOptions ao;
        ao.device = a.audio_device;
        t.player = std::make_unique<viewer::AudioPlayer>(replay::read_wav(*wav), ao);
        t.line = "audio: " + wav->filename().string() + " on ALSA '" + a.audio_device + "'";
    } catch (const std::exception& e) {
        t.error = e.what();
        std::fprintf(stderr, "mofrag: view: audio off, playing silently (%s)\n", t.error.c_str());
        t.line = "audio off: " + t.error;
    }
    return t;
}

// The reference video's table: --video-table, else TAKE.video.json beside the take when there
// is one. A table named on the command line must read; one found beside the take that does
// not is a warning, and the take plays without the panel.
std::shared_ptr<const VideoTable> reference_video(const ViewArgs& a, const std::filesystem::path& take) {
    if (a.no_video) return nullptr;
    if (!a.video_table.empty()) return std::make_shared<const VideoTable>(replay::read_video_table(a.video_table));
    const std::filesystem::path table = replay::video_table_path_for(take);
    std::error_code ec;
    if (!std::filesystem::is_regular_file(table, ec)) return nullptr;
    try {
        return std::make_shared<const VideoTable>(replay::read_video_table(table));
    } catch (const Error& e) {
        std::fprintf(stderr, "mofrag: view: reference video off: %s\n", e.what());
        return nullptr;
    }
}

nlohmann::json reference_video_json(const VideoTable& t, const viewer::VideoPanelSummary& p) {
    return {{"table", replay::json_path(t.table)},
            {"video", replay::json_path(t.video)},
            {"status", p.status},
            {"video_frame", p.video_frame},
            {"wanted_frame", p.wanted_frame},
            {"mocap_frame", p.mocap_frame},
            {"image", {p.x, p.y, p.width, p.height}}};
}

// A recording session on the feed with its panel in the monitor: the session's own engine
// drives the window (so the monitor shows what the takes record); its keys and buttons, and
// lines on stdin, give its commands; closing the window ends it.
int run_view_session(const ViewArgs& a, viewer::ViewerOptions vo) {
    session::SessionOptions o = session_options(a.session, a.feed);
    const live::PlayerOptions po = player_options(a, "feed " + a.feed);
    o.face = po.face;
    o.engine = po.engine;
    auto panel = std::make_shared<session::PanelCommands>();
    o.panel = panel;
    o.end_of_input_quits = false;
    const bool json = a.json;
    o.ui = [json](const std::string& line) { (json ? std::cerr : std::cout) << line << std::endl; };
    if (!o.trigger.empty()) o.trigger_device = hardware::open_trigger(o.trigger);  // fails before the window opens
    vo.title = "mofrag view - session " + a.session.corpus + " - feed " + a.feed;
    vo.first_state_timeout_s = 0;  // the session gives up on a silent feed itself
    viewer::Viewer v(vo);           // fails early (no display) before connecting
    o.monitor = [&v](std::shared_ptr<const ViewState> s) { v.publish(std::move(s)); };
    session::SessionSummary sum;
    std::exception_ptr error;
    std::thread worker([&] {
        try {
            sum = session::run_session(o, std::cin);
        } catch (...) {
            error = std::current_exception();
        }
        v.close();
    });
    viewer::ViewerSummary vs;
    try {
        vs = v.run(panel.get());
    } catch (...) {
        panel->push("q");
        worker.join();
        throw;
    }
    panel->push("q");  // the window closed: a take in progress is written, then the session ends
    worker.join();
    if (error) std::rethrow_exception(error);
    if (json) {
        nlohmann::json j = nlohmann::json::parse(session::summary_json(sum));
        j["view"] = {{"ui_frames", vs.ui_frames}, {"states_seen", vs.states_seen}, {"seconds", vs.seconds},
                     {"ui_fps", vs.ui_fps},       {"gl_renderer", vs.gl_renderer}, {"screenshot", vs.screenshot_written ? a.screenshot : ""}};
        std::cout << j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace) << '\n';
    } else {
        std::cout << session_summary_line(sum) << '\n';
        std::printf("view: %lld UI frames in %.1f s (%.1f fps, %s)\n", static_cast<long long>(vs.ui_frames), vs.seconds,
                    vs.ui_fps, vs.gl_renderer.c_str());
        if (vs.screenshot_written) std::printf("screenshot: %s\n", a.screenshot.c_str());
    }
    return 0;
}

int run_view(const ViewArgs& a) {
    if (a.input.empty() == a.feed.empty()) throw UsageError("view needs exactly one of INPUT or --feed HOST[:PORT]");
    if (!a.feed.empty() && (!a.video_table.empty() || a.seek_frame != ViewArgs::kNoSeek || a.start_paused))
        throw UsageError("--video-table, --seek-frame and --start-paused need a take, not --feed");
    viewer::ViewerOptions vo = viewer_options(a);
    if (a.puppet() && (!a.session.corpus.empty() || !a.session.prompts.empty()))
        throw UsageError("--live-link and --osc do not go with --session");
    if (!a.session.corpus.empty() || !a.session.prompts.empty()) {
        if (a.feed.empty()) throw UsageError("--session needs --feed HOST[:PORT] (a session records a live feed)");
        if (a.session.corpus.empty() || a.session.prompts.empty()) throw UsageError("--session DIR needs --prompts FILE, and --prompts needs --session");
        if (!a.record.empty()) throw UsageError("--record does not go with --session (the session writes the takes)");
        return run_view_session(a, vo);
    }
    if (a.puppet()) {
        if (a.feed.empty())
            throw UsageError("--live-link and --osc need --feed HOST[:PORT] (a live feed drives the character)");
        if (a.binding.empty() || a.rig == "procedural" || a.rig == "none")
            throw UsageError("--live-link and --osc need --binding BINDING.json and --rig DIR (the rig the binding is on)");
    }
    if (!a.session.trigger.empty() && a.feed.empty())
        throw UsageError("--trigger needs --feed HOST[:PORT] (a pedal starts and stops recordings of a live feed)");
    if (!a.session.video.empty() && a.feed.empty())
        throw UsageError("--video needs --feed HOST[:PORT] (the reference video is recorded beside recordings of a live feed)");
    if (!a.session.video_size.empty() && a.session.video.empty()) throw UsageError("--video-size needs --video");
    if (!a.feed.empty()) {
        auto [host, port] = capture::parse_feed_address(a.feed);
        live::PlayerOptions po = player_options(a, "feed " + a.feed);
        // The reference video opens before the window (a missing camera is the one line the
        // user sees) and records beside each recording, on the clock the feed is stamped on.
        SteadyClock clock;
        po.clock = &clock;
        std::unique_ptr<hardware::ReferenceVideo> video;
        nlohmann::json videos = nlohmann::json::array();
        if (!a.session.video.empty()) {
            if (!a.record.empty() && std::filesystem::path(a.session.video) == hardware::ReferenceVideo::video_path_for(a.record))
                throw UsageError("--video " + a.session.video + " would be overwritten by the recording");
            video = std::make_unique<hardware::ReferenceVideo>(
                a.session.video, clock,
                a.session.video_size.empty() ? hardware::VideoMode{} : hardware::parse_video_mode(a.session.video_size));
        }
        // The camera in the monitor's reference video panel, live (unless --no-video).
        std::shared_ptr<viewer::LiveVideo> live_video;
        if (video && !a.no_video) {
            live_video = std::make_shared<viewer::LiveVideo>(video->info().source, video->info().format);
            vo.live_video = live_video;
        }
        if (video) {
            po.record_hooks.started = [&video, live_video](const std::filesystem::path& take) {
                video->start(take);
                if (live_video) live_video->set_recording(true);
                if (!video->note().empty()) std::fprintf(stderr, "mofrag: view: %s\n", video->note().c_str());
            };
            po.record_hooks.stopped = [&video, &videos, live_video](const live::RecordedTake& t) {
                if (live_video) live_video->set_recording(false);
                const hardware::TakeVideo tv = video->finish({t.first_frame_time_s, t.rate_hz, t.first_frame, t.frames});
                if (!tv.problem.empty()) std::fprintf(stderr, "mofrag: view: %s: video: %s\n", t.path.c_str(), tv.problem.c_str());
                videos.push_back({{"take", t.path.string()},
                                  {"file", tv.video.file.string()},
                                  {"table", tv.table.string()},
                                  {"frames_captured", tv.video.frames_captured},
                                  {"frames_written", tv.video.frames_written},
                                  {"frames_dropped", tv.video.frames_dropped},
                                  {"frames_lost", tv.video.frames_lost},
                                  {"error", tv.problem}});
            };
        }
        // A pedal fails at once, before the window opens; its buttons record and mark.
        if (!a.session.trigger.empty()) {
            const std::shared_ptr<hardware::UsbTrigger> trigger = hardware::open_trigger(a.session.trigger);
            po.commands = hardware::trigger_commands(trigger, [](const std::string& m) { std::fprintf(stderr, "mofrag: view: %s\n", m.c_str()); });
        }
        // The character: the feed's frames solved onto the rig and sent every frame, from the
        // engine the window shows (its face is the binding's).
        std::vector<std::unique_ptr<stream::FaceOutput>> outputs;
        std::unique_ptr<live::SolveSink> puppet;
        if (a.puppet()) {
            outputs = stream::open_outputs(a.out);
            std::vector<stream::FaceOutput*> to;
            for (const auto& o : outputs) to.push_back(o.get());
            const live::PuppetRig rig = live::load_puppet_rig(a.binding, a.rig, solve::SolverOptions{});
            po.face = rig.face;
            puppet = live::puppet_sink(rig, std::move(to));
            po.sinks.push_back(puppet.get());
        }
        vo.title = "mofrag view - feed " + a.feed;
        vo.first_state_timeout_s = 30;
        viewer::Viewer v(vo);  // fails early (no display) before connecting
        // No feed at the address: the window closes and the reason is the one line printed.
        if (!(a.session.feed_timeout_s >= 0)) throw UsageError("--feed-timeout must be ≥ 0 s");
        po.feed_timeout_s = a.session.feed_timeout_s;
        po.on_feed_failure = [&v](const std::string&) { v.close(); };
        if (live_video)
            video->preview([live_video](const hardware::VideoFrame& f) {
                live_video->post(f.bgr.data(), f.width, f.height, f.sequence);
            });
        live::Player player(host, port, po, [&v](std::shared_ptr<const ViewState> s) { v.publish(std::move(s)); });
        player.start();
        const viewer::ViewerSummary s = v.run(&player);
        player.stop();
        if (!player.feed_failure().empty()) throw Error("view: cannot reach the feed " + player.feed_failure());
        if (!player.output_failure().empty()) throw Error("view: " + player.output_failure());
        nlohmann::json extra = nlohmann::json::object();
        if (puppet) {
            extra["solve"] = {{"frames", puppet->frames()}, {"invalid_frames", puppet->invalid_frames()},
                              {"mean_solve_us", puppet->mean_solve_us()}, {"max_solve_us", puppet->max_solve_us()}};
            extra["outputs"] = outputs_json(outputs);
        }
        if (video) extra["videos"] = videos;
        if (live_video)
            extra["reference_video"] = {{"live", video->info().source},
                                        {"status", s.reference_video.status},
                                        {"video_frame", s.reference_video.video_frame},
                                        {"frames_shown", live_video->posted()},
                                        {"image", {s.reference_video.x, s.reference_video.y, s.reference_video.width,
                                                   s.reference_video.height}}};
        print_summary(a, s, player, extra);
        if (!a.json)
            for (const auto& o : outputs)
                std::printf("%s: %lld frames solved and sent, %lld datagrams, %lld send errors\n", o->describe().c_str(),
                            static_cast<long long>(o->stats().frames), static_cast<long long>(o->stats().datagrams),
                            static_cast<long long>(o->stats().errors));
        if (!a.json)
            for (const auto& j : videos)
                if (j["frames_written"].get<std::int64_t>() > 0)
                    std::printf("recorded video: %s (%lld frames), %s\n", j["file"].get<std::string>().c_str(),
                                static_cast<long long>(j["frames_written"].get<std::int64_t>()),
                                j["table"].get<std::string>().c_str());
        return 0;
    }
    live::TakeInput in = live::load_take_input(a.input);
    live::PlayerOptions po = player_options(a, in.path.string());
    vo.title = "mofrag view - " + in.path.string();
    vo.reference_video = reference_video(a, in.path);
    std::int64_t seek_row = -1;
    if (a.seek_frame != ViewArgs::kNoSeek && !in.take.frames.empty()) {
        const std::int64_t first = in.take.frames.front().index;
        seek_row = a.seek_frame - first;
        if (seek_row < 0 || seek_row >= in.take.frame_count())
            throw UsageError("--seek-frame " + std::to_string(a.seek_frame) + " is outside the take (frames " +
                             std::to_string(first) + ".." + std::to_string(first + in.take.frame_count() - 1) + ")");
    }
    viewer::Viewer v(vo);
    TakeAudio audio = open_audio(a, in.audio);
    live::Player player(std::move(in.take), po, [&v](std::shared_ptr<const ViewState> s) { v.publish(std::move(s)); },
                        audio.player.get(), audio.line);
    if (!player.face_note().empty()) std::fprintf(stderr, "mofrag: view: markers only (%s)\n", player.face_note().c_str());
    // Before the player's thread starts, so that its first published frame is this one.
    if (a.start_paused) player.set_playing(false);
    if (seek_row >= 0) player.seek(seek_row);
    player.start();
    const viewer::ViewerSummary s = v.run(&player);
    player.stop();
    nlohmann::json extra = nlohmann::json::object();
    if (vo.reference_video) extra["reference_video"] = reference_video_json(*vo.reference_video, s.reference_video);
    if (in.audio)
        extra["audio"] = {{"file", in.audio->string()},         {"device", a.audio_device},
                          {"playing", audio.player != nullptr}, {"error", audio.error},
                          {"position_s", audio.player ? audio.player->position_s() : 0.0},
                          {"written_s", audio.player ? audio.player->written_s() : 0.0}};
    print_summary(a, s, player, extra);
    return 0;
}

}  // namespace

void add_view_command(CLI::App& app, Run& run) {
    auto a = std::make_shared<ViewArgs>();
    auto* sub = app.add_subcommand("view", "Open the capture monitor window on a take, a synthesis output or a live feed");
    sub->add_option("input", a->input, "Take (.c3d, .trc) or synthesis output folder");
    sub->add_option("--feed", a->feed, "Live feed HOST[:PORT] (Vicon DataStream; default port 801)");
    sub->add_option("--rig", a->rig, "Face rig: procedural, a rig folder, or none")->capture_default_str();
    sub->add_option("--mesh", a->mesh, "Face mesh OBJ (with --layout)");
    sub->add_option("--layout", a->layout, "Layout JSON binding markers to mesh vertices");
    sub->add_option("--binding", a->binding, "BINDING.json from `mofrag bind` (instead of --rig/--mesh/--layout)");
    sub->add_option("--method", a->method, "Deformer: bids, rbf, linear")->capture_default_str();
    sub->add_option("--size", a->size, "Window size WIDTHxHEIGHT")->capture_default_str();
    sub->add_option("--screenshot", a->screenshot, "Write the window as PNG after --after-frames frames, then close");
    sub->add_option("--after-frames", a->after_frames, "Frames drawn before the screenshot")->capture_default_str();
    sub->add_option("--record-after-frames", a->record_after_frames, "Press the record button after N frames");
    sub->add_option("--exit-after-frames", a->exit_after_frames, "Close after N frames");
    sub->add_option("--resize-after-frames", a->resize_after_frames, "Resize the window to 640x480 after N frames")
        ->group("");
    sub->add_option("--record-dir", a->record_dir, "Folder for recordings (view_DATE_TIME.c3d)")->capture_default_str();
    sub->add_option("--record", a->record, "Record to this C3D file instead");
    sub->add_option("--audio-device", a->audio_device, "ALSA PCM for the audio of a synthesis output")
        ->capture_default_str();
    sub->add_flag("--no-audio", a->no_audio, "Do not play the audio");
    sub->add_option("--up-axis", a->up_axis, "Display up: auto (takes and feeds are Z-up), y or z")
        ->capture_default_str();
    sub->add_flag("--keep-open", a->keep_open, "Stay open after the --screenshot")->group("");
    sub->add_flag("--wireframe", a->wireframe, "Start with the wireframe on");
    sub->add_flag("--show-surface", a->show_surface, "Start with the Bezier control surface drawn (key S)");
    sub->add_flag("--no-triangulation", a->no_triangulation, "Start with the control triangulation hidden (key T)");
    sub->add_option("--video-table", a->video_table,
                    "Reference video's frame-time table (default: TAKE.video.json beside the take, if there)");
    sub->add_flag("--no-video", a->no_video, "Do not show the reference video panel");
    sub->add_option("--seek-frame", a->seek_frame, "Start at this take frame number (as stored in the file)");
    sub->add_flag("--start-paused", a->start_paused, "Start paused (on the first frame, or on --seek-frame)");
    sub->add_option("--live-link", a->out.live_link,
                    "With --feed, --binding and --rig DIR: send the solved ARKit weights as Live Link Face packets to HOST:PORT");
    sub->add_option("--osc", a->out.osc, "With --feed, --binding and --rig DIR: send the solved weights as OSC to HOST:PORT");
    sub->add_option("--subject", a->out.subject, "Live Link subject name")->capture_default_str();
    sub->add_flag("--json", a->json, "Print the summary as JSON");
    add_session_options(sub, a->session, "--session", false, "--capture-device");
    sub->callback([&run, a] { run = [a] { return run_view(*a); }; });
}

}  // namespace mofrag::app
