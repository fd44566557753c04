#include "viewer/viewer.h"

#include "viewer/detail/gl.h"  // before GLFW: GL prototypes
#define GLFW_INCLUDE_NONE
#include <GLFW/glfw3.h>
#include <backends/imgui_impl_glfw.h>
#include <backends/imgui_impl_opengl3.h>
#include <imgui.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <string>
#include <thread>
#include <vector>

#include "core/error.h"
#include "viewer/detail/gl.h"
#include "viewer/detail/glfw_context.h"
#include "viewer/offscreen.h"
#include "viewer/video_panel.h"

namespace mofrag::viewer {

bool ViewerOptions::valid(std::string* why) const {
    auto fail = [&](const std::string& w) {
        if (why) *why = w;
        return false;
    };
    if (width < 64 || height < 64 || width > 8192 || height > 8192) return fail("window size must be 64..8192 pixels");
    if (screenshot_after_frames < 0) return fail("--after-frames must be ≥ 0");
    if (resize_width < 16 || resize_height < 16) return fail("resize size must be ≥ 16 pixels");
    if (first_state_timeout_s < 0) return fail("first-state timeout must be ≥ 0 s");
    return render.valid(why);
}

namespace {

using Clock = std::chrono::steady_clock;

const char* state_name(SampleState s) {
    switch (s) {
        case SampleState::Measured: return "measured";
        case SampleState::Predicted: return "predicted";
        case SampleState::Filled: return "filled";
        case SampleState::Rejected: return "rejected";
        case SampleState::Occluded: return "occluded";
    }
    return "?";
}

ImVec4 im_color(SampleState s) {
    auto c = state_color(s);
    return ImVec4(c[0], c[1], c[2], 1.f);
}

// Last few seconds of the selected marker's coordinates for the strip chart.
struct StripChart {
    static constexpr int kSamples = 480;
    int marker = -1;
    std::vector<float> x, y, z;
    std::int64_t last_frame = -1;
    void reset(int m) {
        marker = m;
        x.clear();
        y.clear();
        z.clear();
        last_frame = -1;
    }
    void add(const ViewState& s) {
        if (marker < 0 || marker >= s.marker_count() || s.frame_index == last_frame) return;
        last_frame = s.frame_index;
        if (static_cast<int>(x.size()) >= kSamples) {
            x.erase(x.begin());
            y.erase(y.begin());
            z.erase(z.begin());
        }
        x.push_back(static_cast<float>(s.markers(marker, 0)));
        y.push_back(static_cast<float>(s.markers(marker, 1)));
        z.push_back(static_cast<float>(s.markers(marker, 2)));
    }
};

}  // namespace

struct Viewer::Impl {
    ViewerOptions options;
    GLFWwindow* window = nullptr;
    std::unique_ptr<Renderer> renderer;
    std::atomic<std::shared_ptr<const ViewState>> latest;
    std::atomic<bool> close_requested{false};
    bool imgui_ready = false;
};

Viewer::Viewer(const ViewerOptions& options) : impl_(std::make_unique<Impl>()) {
    std::string why;
    if (!options.valid(&why)) throw UsageError(why);
    impl_->options = options;
    detail::acquire_glfw();
    try {
        impl_->window = detail::create_gl_window(options.width, options.height, options.title.c_str(), true);
    } catch (...) {
        detail::release_glfw();
        throw;
    }
    glfwMakeContextCurrent(impl_->window);
    glfwSwapInterval(options.vsync ? 1 : 0);
    impl_->renderer = std::make_unique<Renderer>();
    IMGUI_CHECKVERSION();
    ImGui::CreateContext();
    ImGui::GetIO().IniFilename = nullptr;  // layout is fixed; no imgui.ini beside the user's files
    ImGui::StyleColorsDark();
    ImGui_ImplGlfw_InitForOpenGL(impl_->window, true);
    ImGui_ImplOpenGL3_Init("#version 330 core");
    impl_->imgui_ready = true;
}

Viewer::~Viewer() {
    glfwMakeContextCurrent(impl_->window);
    impl_->renderer.reset();
    if (impl_->imgui_ready) {
        ImGui_ImplOpenGL3_Shutdown();
        ImGui_ImplGlfw_Shutdown();
        ImGui::DestroyContext();
    }
    glfwDestroyWindow(impl_->window);
    detail::release_glfw();
}

void Viewer::publish(std::shared_ptr<const ViewState> state) noexcept { impl_->latest.store(std::move(state)); }

void Viewer::close() noexcept { impl_->close_requested = true; }

namespace {

constexpr ImGuiWindowFlags kFixedPanel =
    ImGuiWindowFlags_NoMove | ImGuiWindowFlags_NoResize | ImGuiWindowFlags_NoCollapse;
constexpr float kLeftPanelWidth = 330.f;
constexpr float kRightPanelWidth = 300.f;

double seconds_between(Clock::time_point a, Clock::time_point b) { return std::chrono::duration<double>(b - a).count(); }

std::string marker_name(const ViewState& s, int i, const std::string& fallback) {
    return s.layout && i < s.layout->size() ? (*s.layout)[i].name : fallback;
}

// Framebuffer (pixels) and window (screen coordinates) sizes of one frame; they differ on
// high-DPI screens.
struct FrameSize {
    int fb_w = 0, fb_h = 0, win_w = 0, win_h = 0;
};

// One run() of the monitor: what it keeps between frames, and one function per step of a
// frame (input, scene, each panel, scripted hooks, timing).
class UiLoop {
public:
    UiLoop(GLFWwindow* window, Renderer& renderer, const ViewerOptions& options, ViewController* controller)
        : window_(window), renderer_(renderer), o_(options), controller_(controller), ro_(options.render),
          selected_(options.select_marker), auto_select_(selected_ < 0) {
        if (options.reference_video && !options.reference_video->frames.empty())
            video_ = std::make_unique<VideoPanel>(options.reference_video, options.screenshot.empty());
        else if (options.live_video)
            video_ = std::make_unique<VideoPanel>(options.live_video);
    }

    ViewerSummary run(const std::atomic<std::shared_ptr<const ViewState>>& latest, const std::atomic<bool>& close);

private:
    void wait_for_first_state();
    void adopt(const std::shared_ptr<const ViewState>& s);
    void follow_selection(const ViewState& s);
    FrameSize frame_size() const;
    bool draw_frame(const ViewState& s, const FrameSize& fs);
    void camera_input(const ImGuiIO& io);
    void key_input(const ViewState& s);
    Clock::time_point draw_scene(const ViewState& s, const FrameSize& fs);
    void hover_label(const ViewState& s, const FrameSize& fs, const ImGuiIO& io);
    void capture_panel(const ViewState& s, const FrameSize& fs);
    void feed_status(const ViewState& s, const FrameSize& fs);
    void recording_controls(const ViewState& s);
    void playback_controls(const ViewState& s);
    void display_toggles();
    void markers_panel(const ViewState& s, const FrameSize& fs);
    void selected_marker_panel(const ViewState& s, const FrameSize& fs);
    void session_panel(const ViewState& s, const FrameSize& fs);
    bool session_keys(const ViewState& s);
    bool scripted_hooks(const FrameSize& fs);
    bool screenshot_due();
    void write_screenshot(const FrameSize& fs);
    void count_fps();
    ViewerSummary finish();

    GLFWwindow* window_;
    Renderer& renderer_;
    const ViewerOptions& o_;
    ViewController* controller_;
    ViewerSummary summary_;
    RenderOptions ro_;
    Camera camera_;
    bool framed_ = false;
    std::shared_ptr<const ViewState> shown_;
    StripChart chart_;
    int selected_;
    bool auto_select_;
    bool recording_requested_ = false;
    Clock::time_point t_start_ = Clock::now();
    Clock::time_point t_first_{};
    std::int64_t frames_with_state_ = 0;
    double upload_s_ = 0, scene_s_ = 0, panels_s_ = 0, swap_s_ = 0;  // per phase, summed
    double fps_shown_ = 0;  // UI frame rate shown in the panel
    Clock::time_point fps_t0_ = Clock::now();
    int fps_frames_ = 0;
    std::unique_ptr<VideoPanel> video_;  // reference video panel (viewer/video_panel.h), if any
    Clock::time_point screenshot_wait_{};
};

ViewerSummary UiLoop::run(const std::atomic<std::shared_ptr<const ViewState>>& latest, const std::atomic<bool>& close) {
    summary_.gl_renderer = reinterpret_cast<const char*>(glGetString(GL_RENDERER));
    while (!glfwWindowShouldClose(window_) && !close) {
        glfwPollEvents();
        std::shared_ptr<const ViewState> s = latest.load();
        if (!s) {
            wait_for_first_state();
            continue;
        }
        adopt(s);
        const FrameSize fs = frame_size();
        if (fs.fb_w <= 0 || fs.fb_h <= 0) {  // minimised
            std::this_thread::sleep_for(std::chrono::milliseconds(10));
            continue;
        }
        if (draw_frame(*s, fs)) break;
    }
    if (recording_requested_ && controller_ && shown_ && shown_->recording) controller_->set_recording(false);
    return finish();
}

void UiLoop::wait_for_first_state() {
    if (o_.first_state_timeout_s > 0 && seconds_between(t_start_, Clock::now()) > o_.first_state_timeout_s)
        throw Error("no frames arrived within " + std::to_string(static_cast<int>(o_.first_state_timeout_s)) + " s");
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
    // keep the window responsive while waiting
    int w = 0, h = 0;
    glfwGetFramebufferSize(window_, &w, &h);
    glViewport(0, 0, w, h);
    glClearColor(ro_.background[0], ro_.background[1], ro_.background[2], 1);
    glClear(GL_COLOR_BUFFER_BIT);
    glfwSwapBuffers(window_);
}

// Takes the newest state for this frame: counts it, frames the camera on the first one and
// keeps the selection and its strip chart in step.
void UiLoop::adopt(const std::shared_ptr<const ViewState>& s) {
    if (frames_with_state_ == 0) t_first_ = Clock::now();
    if (s != shown_) {
        ++summary_.states_seen;
        shown_ = s;
    }
    if (!framed_) {
        camera_ = Camera::framing(*s, o_.up_axis);
        framed_ = true;
    }
    follow_selection(*s);
    if (chart_.marker != selected_) chart_.reset(selected_);
    chart_.add(*s);
    ro_.highlight_marker = selected_;
}

void UiLoop::follow_selection(const ViewState& s) {
    if (auto_select_) {  // follow the first occluded marker so the chart shows the gap
        for (int i = 0; i < s.marker_count() && i < static_cast<int>(s.state.size()); ++i)
            if (s.state[static_cast<size_t>(i)] == SampleState::Occluded) {
                selected_ = i;
                auto_select_ = false;
                break;
            }
        if (auto_select_ && selected_ < 0 && s.marker_count() > 0) selected_ = 0;
    }
    if (selected_ >= s.marker_count()) selected_ = s.marker_count() > 0 ? 0 : -1;
}

FrameSize UiLoop::frame_size() const {
    FrameSize fs;
    glfwGetFramebufferSize(window_, &fs.fb_w, &fs.fb_h);
    glfwGetWindowSize(window_, &fs.win_w, &fs.win_h);
    return fs;
}

// Returns true when a scripted exit fired.
bool UiLoop::draw_frame(const ViewState& s, const FrameSize& fs) {
    ImGui_ImplOpenGL3_NewFrame();
    ImGui_ImplGlfw_NewFrame();
    ImGui::NewFrame();
    const ImGuiIO& io = ImGui::GetIO();
    if (!io.WantCaptureMouse) camera_input(io);
    if (!io.WantCaptureKeyboard) key_input(s);

    const Clock::time_point t_panels = draw_scene(s, fs);
    if (!io.WantCaptureMouse && fs.win_w > 0) hover_label(s, fs, io);
    capture_panel(s, fs);
    markers_panel(s, fs);
    selected_marker_panel(s, fs);
    if (s.session) session_panel(s, fs);
    if (video_) video_->draw(s, fs.win_w, fs.win_h, fs.win_w > 0 ? static_cast<float>(fs.fb_w) / fs.win_w : 1.f);

    ImGui::Render();
    const auto t_swap = Clock::now();
    panels_s_ += seconds_between(t_panels, t_swap);
    ImGui_ImplOpenGL3_RenderDrawData(ImGui::GetDrawData());
    ++frames_with_state_;
    ++summary_.ui_frames;
    const bool exit_now = scripted_hooks(fs);
    glfwSwapBuffers(window_);
    swap_s_ += seconds_between(t_swap, Clock::now());
    summary_.width = fs.fb_w;
    summary_.height = fs.fb_h;
    count_fps();
    return exit_now;
}

// Left drag orbits, right drag pans, wheel zooms.
void UiLoop::camera_input(const ImGuiIO& io) {
    if (ImGui::IsMouseDragging(ImGuiMouseButton_Left)) {
        camera_.yaw_deg -= io.MouseDelta.x * 0.4f;
        camera_.pitch_deg = std::clamp(camera_.pitch_deg + io.MouseDelta.y * 0.4f, -89.f, 89.f);
    }
    if (ImGui::IsMouseDragging(ImGuiMouseButton_Right)) {
        Eigen::Matrix4f v = camera_.view();
        Eigen::Vector3f right = v.block<1, 3>(0, 0).transpose(), up = v.block<1, 3>(1, 0).transpose();
        float k = camera_.distance_mm * 0.0015f;
        camera_.target += (-io.MouseDelta.x * right + io.MouseDelta.y * up) * k;
    }
    if (io.MouseWheel != 0) camera_.distance_mm *= std::pow(0.9f, io.MouseWheel);
}

void UiLoop::key_input(const ViewState& s) {
    const bool session = session_keys(s);
    if (ImGui::IsKeyPressed(GLFW_KEY_SPACE) && controller_) controller_->set_playing(!s.playing);
    if (ImGui::IsKeyPressed(GLFW_KEY_RIGHT) && controller_) controller_->step(1);
    if (ImGui::IsKeyPressed(GLFW_KEY_LEFT) && controller_) controller_->step(-1);
    if (!session && ImGui::IsKeyPressed(GLFW_KEY_R, false) && controller_) {
        recording_requested_ = !s.recording;
        controller_->set_recording(recording_requested_);
        summary_.record_pressed = true;
    }
    if (ImGui::IsKeyPressed(GLFW_KEY_W, false)) ro_.wireframe = !ro_.wireframe;
    if (!session && ImGui::IsKeyPressed(GLFW_KEY_M, false)) ro_.mesh = !ro_.mesh;
    if (ImGui::IsKeyPressed(GLFW_KEY_T, false)) ro_.triangulation = !ro_.triangulation;
    if (!session && ImGui::IsKeyPressed(GLFW_KEY_S, false)) ro_.control_surface = !ro_.control_surface;
    if (ImGui::IsKeyPressed(GLFW_KEY_F, false)) camera_ = Camera::framing(s, o_.up_axis);
    if (ImGui::IsKeyPressed(GLFW_KEY_ESCAPE, false)) glfwSetWindowShouldClose(window_, GLFW_TRUE);
}

// The 3-D scene under the panels; returns when it finished (the panels' phase starts).
Clock::time_point UiLoop::draw_scene(const ViewState& s, const FrameSize& fs) {
    const auto t_scene = Clock::now();
    renderer_.draw(s, camera_, fs.fb_w, fs.fb_h, ro_);
    const auto t_done = Clock::now();
    upload_s_ += renderer_.last_upload_ms() * 1e-3;
    scene_s_ += seconds_between(t_scene, t_done) - renderer_.last_upload_ms() * 1e-3;
    return t_done;
}

// Nearest marker within 10 px of the cursor: a tooltip, and a click selects it.
void UiLoop::hover_label(const ViewState& s, const FrameSize& fs, const ImGuiIO& io) {
    const float sx = static_cast<float>(fs.fb_w) / static_cast<float>(fs.win_w);
    int best = -1;
    float best_d = 10.f * sx;
    for (int i = 0; i < s.marker_count(); ++i) {
        auto p = renderer_.project(s.markers.row(i).transpose().cast<float>());
        if (!p) continue;
        float d = std::hypot(p->x() - io.MousePos.x * sx, p->y() - io.MousePos.y * sx);
        if (d < best_d) {
            best_d = d;
            best = i;
        }
    }
    if (best < 0) return;
    ImGui::BeginTooltip();
    const std::string name = marker_name(s, best, "marker " + std::to_string(best));
    const SampleState st = s.state[static_cast<size_t>(best)];
    ImGui::TextColored(im_color(st), "%s", name.c_str());
    ImGui::Text("%s  (%.1f, %.1f, %.1f) mm", state_name(st), s.markers(best, 0), s.markers(best, 1),
                s.markers(best, 2));
    ImGui::EndTooltip();
    if (ImGui::IsMouseClicked(ImGuiMouseButton_Left)) selected_ = best;
}

// Left panel: feed health, recording, playback and display toggles.
void UiLoop::capture_panel(const ViewState& s, const FrameSize& fs) {
    ImGui::SetNextWindowPos(ImVec2(8, 8), ImGuiCond_Always);
    ImGui::SetNextWindowSize(ImVec2(kLeftPanelWidth, 0), ImGuiCond_Always);
    ImGui::Begin("Capture", nullptr, kFixedPanel);
    feed_status(s, fs);
    ImGui::Separator();
    recording_controls(s);
    if (s.frame_count > 0 && controller_) {  // files only
        ImGui::Separator();
        playback_controls(s);
    }
    ImGui::Separator();
    display_toggles();
    ImGui::End();
}

void UiLoop::feed_status(const ViewState& s, const FrameSize& fs) {
    const FeedStats& f = s.feed;
    ImGui::TextWrapped("%s", f.source.c_str());
    if (f.live) {
        if (f.connected)
            ImGui::TextColored(ImVec4(0.3f, 0.9f, 0.3f, 1), "connected");
        else
            ImGui::TextColored(ImVec4(1, 0.3f, 0.2f, 1), "DISCONNECTED - reconnecting");
        if (f.reconnects > 0) {
            ImGui::SameLine();
            ImGui::Text("(%lld reconnects)", static_cast<long long>(f.reconnects));
        }
    }
    ImGui::Text("feed rate  %6.1f Hz (nominal %.0f)", f.rate_hz, f.nominal_rate_hz);
    ImGui::Text("latency    %6.2f ms (max %.2f)", f.latency_ms, f.latency_max_ms);
    ImGui::Text("received   %lld   dropped %lld", static_cast<long long>(f.received), static_cast<long long>(f.dropped));
    ImGui::Text("UI         %6.1f fps  %dx%d", fps_shown_, fs.fb_w, fs.fb_h);
    ImGui::Text("frame %lld   t = %.3f s", static_cast<long long>(s.frame_index), s.time_s);
    if (s.rigid_residual_mm > 0)
        ImGui::Text("rigid-fit residual %.3f mm", s.rigid_residual_mm);
    else
        ImGui::TextDisabled("rigid-fit residual: none");
    int counts[5] = {};
    for (auto st : s.state) counts[static_cast<int>(st)]++;
    ImGui::TextColored(im_color(SampleState::Measured), "%d meas", counts[1]);
    ImGui::SameLine();
    ImGui::TextColored(im_color(SampleState::Predicted), "%d pred", counts[2]);
    ImGui::SameLine();
    ImGui::TextColored(im_color(SampleState::Filled), "%d fill", counts[3]);
    ImGui::SameLine();
    ImGui::TextColored(im_color(SampleState::Rejected), "%d rej", counts[4]);
    ImGui::SameLine();
    ImGui::TextColored(im_color(SampleState::Occluded), "%d occl", counts[0]);
    if (!s.status.empty()) ImGui::TextColored(ImVec4(1, 0.7f, 0.2f, 1), "%s", s.status.c_str());
    if (!s.audio.empty()) ImGui::TextWrapped("%s", s.audio.c_str());
}

void UiLoop::recording_controls(const ViewState& s) {
    if (controller_) {
        if (ImGui::Button(s.recording ? "Stop (R)" : "Record (R)")) {
            controller_->set_recording(!s.recording);
            summary_.record_pressed = true;
        }
        ImGui::SameLine();
    }
    if (s.recording) {
        ImGui::TextColored(ImVec4(1, 0.15f, 0.15f, 1), "REC");
        ImGui::SameLine();
        ImGui::Text("%lld frames", static_cast<long long>(s.recorded_frames));
    } else {
        ImGui::TextDisabled("not recording");
    }
    if (!s.record_path.empty()) ImGui::TextWrapped("%s", s.record_path.c_str());
}

void UiLoop::playback_controls(const ViewState& s) {
    if (ImGui::Button(s.playing ? "Pause" : "Play")) controller_->set_playing(!s.playing);
    ImGui::SameLine();
    if (ImGui::Button("<")) controller_->step(-1);
    ImGui::SameLine();
    if (ImGui::Button(">")) controller_->step(1);
    ImGui::SameLine();
    ImGui::SetNextItemWidth(110);
    float speed = static_cast<float>(s.speed);
    if (ImGui::SliderFloat("speed", &speed, 0.1f, 4.f, "%.2fx")) controller_->set_speed(speed);
    // The slider runs over the frame numbers the panel shows (the take's own); seek takes a row.
    const long long first = s.frame_index - s.position;
    long long pos = s.frame_index, lo = first, hi = first + std::max<long long>(0, s.frame_count - 1);
    ImGui::SetNextItemWidth(kLeftPanelWidth - 20);
    if (ImGui::SliderScalar("##timeline", ImGuiDataType_S64, &pos, &lo, &hi, "frame %lld")) controller_->seek(pos - first);
}

void UiLoop::display_toggles() {
    ImGui::Checkbox("mesh", &ro_.mesh);
    ImGui::SameLine();
    ImGui::Checkbox("wire", &ro_.wireframe);
    ImGui::SameLine();
    ImGui::Checkbox("markers", &ro_.markers);
    ImGui::Checkbox("triangulation", &ro_.triangulation);
    ImGui::SameLine();
    ImGui::Checkbox("surface (S)", &ro_.control_surface);
    ImGui::SameLine();
    ImGui::Checkbox("axes", &ro_.head_axes);
}

// Right, top: one row per marker (state, occlusion, innovation); a click selects.
void UiLoop::markers_panel(const ViewState& s, const FrameSize& fs) {
    ImGui::SetNextWindowPos(ImVec2(static_cast<float>(fs.win_w) - kRightPanelWidth - 8, 8), ImGuiCond_Always);
    ImGui::SetNextWindowSize(ImVec2(kRightPanelWidth, static_cast<float>(fs.win_h) * 0.55f), ImGuiCond_Always);
    ImGui::Begin("Markers", nullptr, kFixedPanel);
    if (ImGui::BeginTable("markers", 4, ImGuiTableFlags_RowBg | ImGuiTableFlags_ScrollY | ImGuiTableFlags_SizingStretchProp)) {
        ImGui::TableSetupScrollFreeze(0, 1);
        ImGui::TableSetupColumn("marker");
        ImGui::TableSetupColumn("state");
        ImGui::TableSetupColumn("occl %");
        ImGui::TableSetupColumn("innov sd");
        ImGui::TableHeadersRow();
        for (int i = 0; i < s.marker_count() && i < static_cast<int>(s.state.size()); ++i) {
            const auto row = static_cast<size_t>(i);
            ImGui::TableNextRow();
            ImGui::TableNextColumn();
            const std::string name = marker_name(s, i, std::to_string(i));
            if (ImGui::Selectable(name.c_str(), selected_ == i, ImGuiSelectableFlags_SpanAllColumns)) selected_ = i;
            ImGui::TableNextColumn();
            ImGui::TextColored(im_color(s.state[row]), "%s", state_name(s.state[row]));
            ImGui::TableNextColumn();
            if (row < s.occlusion_pct.size()) ImGui::Text("%.1f", s.occlusion_pct[row]);
            ImGui::TableNextColumn();
            if (row < s.innovation.size()) ImGui::Text("%.2f", s.innovation[row]);
        }
        ImGui::EndTable();
    }
    ImGui::End();
}

// Right, below the table: strip charts of the selected marker's coordinates.
void UiLoop::selected_marker_panel(const ViewState& s, const FrameSize& fs) {
    ImGui::SetNextWindowPos(ImVec2(static_cast<float>(fs.win_w) - kRightPanelWidth - 8, static_cast<float>(fs.win_h) * 0.55f + 16),
                            ImGuiCond_Always);
    ImGui::SetNextWindowSize(ImVec2(kRightPanelWidth, 0), ImGuiCond_Always);
    ImGui::Begin("Selected marker", nullptr, kFixedPanel);
    if (selected_ >= 0 && selected_ < s.marker_count()) {
        const std::string name = marker_name(s, selected_, std::to_string(selected_));
        const SampleState st = s.state[static_cast<size_t>(selected_)];
        ImGui::TextColored(im_color(st), "%s: %s", name.c_str(), state_name(st));
        const char* axis[] = {"x", "y", "z"};
        const std::vector<float>* data[] = {&chart_.x, &chart_.y, &chart_.z};
        for (int k = 0; k < 3; ++k) {
            const auto& d = *data[k];
            char overlay[64];
            std::snprintf(overlay, sizeof overlay, "%s %.1f mm", axis[k], d.empty() ? 0.f : d.back());
            ImGui::PlotLines(axis[k], d.data(), static_cast<int>(d.size()), 0, overlay, FLT_MAX, FLT_MAX,
                             ImVec2(kRightPanelWidth - 40, 48));
        }
    } else {
        ImGui::TextDisabled("no marker selected");
    }
    ImGui::End();
}

// The panel's font has ASCII only: the UI's typographic characters in plain letters.
std::string ascii_text(const std::string& in) {
    static const std::pair<const char*, const char*> map[] = {{"\u00b7", "-"}, {"\u2026", "..."}, {"\u2192", "->"},
                                                              {"\u2013", "-"}, {"\u2014", "-"}, {"\u00d7", "x"}};
    std::string out = in;
    for (const auto& [from, to] : map)
        for (auto at = out.find(from); at != std::string::npos; at = out.find(from, at)) {
            out.replace(at, std::strlen(from), to);
            at += std::strlen(to);
        }
    return out;
}

// In a recording session the keys are the session's, as in `mofrag session`: Enter start /
// stop, R retake, S skip, N next, A accept, M mark (the display toggles stay on the panel's
// check boxes). Returns true when a session is shown.
bool UiLoop::session_keys(const ViewState& s) {
    if (!s.session || !controller_) return false;
    const std::pair<int, const char*> keys[] = {{GLFW_KEY_ENTER, ""},  {GLFW_KEY_KP_ENTER, ""}, {GLFW_KEY_R, "r"},
                                                {GLFW_KEY_S, "s"},     {GLFW_KEY_N, "n"},       {GLFW_KEY_A, "a"},
                                                {GLFW_KEY_M, "m"}};
    for (const auto& [key, command] : keys)
        if (ImGui::IsKeyPressed(key, false)) controller_->session_command(command);
    return true;
}

// Bottom, between the side panels: the prompt to read, the take's state and the session's
// controls and log.
void UiLoop::session_panel(const ViewState& s, const FrameSize& fs) {
    const SessionView& v = *s.session;
    const float x = kLeftPanelWidth + 16, w = std::max(240.f, static_cast<float>(fs.win_w) - x - kRightPanelWidth - 16);
    ImGui::SetNextWindowPos(ImVec2(x, static_cast<float>(fs.win_h) - 8), ImGuiCond_Always, ImVec2(0, 1));
    ImGui::SetNextWindowSize(ImVec2(w, 0), ImGuiCond_Always);
    ImGui::Begin("Session", nullptr, kFixedPanel);
    if (v.finished || v.prompt < 0) {
        ImGui::TextColored(ImVec4(0.3f, 0.9f, 0.3f, 1), "session finished: %d recorded, %d skipped of %d", v.recorded,
                           v.skipped, v.prompts);
    } else {
        ImGui::Text("prompt %d/%d   (%d recorded, %d skipped)", v.prompt + 1, v.prompts, v.recorded, v.skipped);
        ImGui::SetWindowFontScale(1.6f);
        ImGui::TextWrapped("%s", ascii_text(v.text).c_str());
        ImGui::SetWindowFontScale(1.f);
        if (v.recording)
            ImGui::TextColored(ImVec4(1, 0.15f, 0.15f, 1), "REC take %d   %.1f s   %d mark(s)", v.takes + 1, v.take_s, v.marks);
        else
            ImGui::TextDisabled("%s   %d take(s) of this prompt", v.vad ? "speak to record" : "ready", v.takes);
        if (controller_) {
            const std::pair<const char*, const char*> buttons[] = {
                {v.recording ? "Stop (Enter)" : "Start (Enter)", ""}, {"Retake (R)", "r"}, {"Skip (S)", "s"},
                {"Next (N)", "n"}, {"Accept (A)", "a"}, {"Mark (M)", "m"}};
            const ImGuiStyle& style = ImGui::GetStyle();
            float left = ImGui::GetContentRegionAvail().x;
            for (const auto& [label, command] : buttons) {
                const float bw = ImGui::CalcTextSize(label).x + 2 * style.FramePadding.x;
                if (label != buttons[0].first) {  // on this row if it fits, else the next
                    if (bw + style.ItemSpacing.x <= left) {
                        ImGui::SameLine();
                        left -= style.ItemSpacing.x;
                    } else {
                        left = ImGui::GetContentRegionAvail().x;
                    }
                }
                if (ImGui::Button(label)) controller_->session_command(command);
                left -= bw;
            }
        }
    }
    if (!v.corpus.empty()) ImGui::TextDisabled("%s", v.corpus.c_str());
    const size_t shown = std::min<size_t>(v.log.size(), 4);
    for (size_t i = v.log.size() - shown; i < v.log.size(); ++i) {
        const std::string line = ascii_text(v.log[i]);
        const bool bad = line.find("FLAGGED") != std::string::npos || line.find("warning") != std::string::npos ||
                         line.find("not ") != std::string::npos;
        if (bad)
            ImGui::TextColored(ImVec4(1, 0.7f, 0.2f, 1), "%s", line.c_str());
        else
            ImGui::TextUnformatted(line.c_str());
    }
    ImGui::End();
}

// Scripted record / resize / screenshot / exit, counted in frames drawn with a state.
// Returns true when the loop should end after this frame.
bool UiLoop::scripted_hooks(const FrameSize& fs) {
    if (o_.record_after_frames >= 0 && frames_with_state_ == o_.record_after_frames + 1 && controller_) {
        controller_->set_recording(true);
        recording_requested_ = true;
        summary_.record_pressed = true;
    }
    if (o_.resize_after_frames >= 0 && frames_with_state_ == o_.resize_after_frames + 1)
        glfwSetWindowSize(window_, o_.resize_width, o_.resize_height);
    bool exit_now = false;
    if (!o_.screenshot.empty() && !summary_.screenshot_written && screenshot_due()) {
        write_screenshot(fs);
        summary_.screenshot_written = true;
        if (!o_.keep_open) exit_now = true;
    }
    if (o_.exit_after_frames >= 0 && frames_with_state_ >= o_.exit_after_frames) exit_now = true;
    return exit_now;
}

// After the frames asked for, and once the reference video (if any) shows the frame that
// goes with the state drawn: its decoder runs on its own thread (at most 60 s more: a
// machine busy with other work may hold it up that long).
bool UiLoop::screenshot_due() {
    if (frames_with_state_ <= o_.screenshot_after_frames) return false;
    if (!video_ || video_->in_step()) return true;
    if (screenshot_wait_ == Clock::time_point{}) screenshot_wait_ = Clock::now();
    return seconds_between(screenshot_wait_, Clock::now()) > 60;
}

// The back buffer as drawn (scene and panels), before the swap.
void UiLoop::write_screenshot(const FrameSize& fs) {
    Image img;
    img.width = fs.fb_w;
    img.height = fs.fb_h;
    std::vector<std::uint8_t> raw(static_cast<size_t>(fs.fb_w) * fs.fb_h * 3);
    glPixelStorei(GL_PACK_ALIGNMENT, 1);
    glReadBuffer(GL_BACK);
    glReadPixels(0, 0, fs.fb_w, fs.fb_h, GL_RGB, GL_UNSIGNED_BYTE, raw.data());
    img.rgb.resize(raw.size());
    const size_t row = static_cast<size_t>(fs.fb_w) * 3;
    for (int y = 0; y < fs.fb_h; ++y)  // GL rows start at the bottom
        std::copy_n(&raw[static_cast<size_t>(fs.fb_h - 1 - y) * row], row, &img.rgb[static_cast<size_t>(y) * row]);
    write_png(o_.screenshot, img);
}

// UI frame rate for the panel, over windows of at least half a second.
void UiLoop::count_fps() {
    ++fps_frames_;
    const double dt = seconds_between(fps_t0_, Clock::now());
    if (dt >= 0.5) {
        fps_shown_ = fps_frames_ / dt;
        fps_frames_ = 0;
        fps_t0_ = Clock::now();
    }
}

ViewerSummary UiLoop::finish() {
    if (video_) summary_.reference_video = video_->summary();
    summary_.seconds = frames_with_state_ > 0 ? seconds_between(t_first_, Clock::now()) : 0;
    if (summary_.ui_frames > 0) {
        const double k = 1e3 / static_cast<double>(summary_.ui_frames);
        summary_.upload_ms = upload_s_ * k;
        summary_.scene_ms = scene_s_ * k;
        summary_.panels_ms = panels_s_ * k;
        summary_.swap_ms = swap_s_ * k;
    }
    if (summary_.seconds > 0) {
        summary_.ui_fps = static_cast<double>(summary_.ui_frames) / summary_.seconds;
        summary_.state_fps = static_cast<double>(summary_.states_seen) / summary_.seconds;
    }
    return summary_;
}

}  // namespace

ViewerSummary Viewer::run(ViewController* controller) {
    UiLoop loop(impl_->window, *impl_->renderer, impl_->options, controller);
    return loop.run(impl_->latest, impl_->close_requested);
}

}  // namespace mofrag::viewer
