#include "viewer/viewer.h"

#include "viewer/gl.h"  // before GLFW: GL prototypes
#define GLFW_INCLUDE_NONE
#include <GLFW/glfw3.h>
#include <backends/imgui_impl_glfw.h>
#include <backends/imgui_impl_opengl3.h>
#include <imgui.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <thread>
#include <vector>

#include "core/error.h"
#include "viewer/gl.h"
#include "viewer/glfw_context.h"
#include "viewer/offscreen.h"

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

ViewerSummary Viewer::run(ViewController* controller) {
    Impl& m = *impl_;
    const ViewerOptions& o = m.options;
    ViewerSummary summary;
    summary.gl_renderer = reinterpret_cast<const char*>(glGetString(GL_RENDERER));
    RenderOptions ro = o.render;
    Camera camera;
    bool framed = false;
    std::shared_ptr<const ViewState> shown;
    StripChart chart;
    int selected = o.select_marker;
    bool auto_select = selected < 0;
    bool recording_requested = false;
    float speed = 1.f;
    const auto t_start = Clock::now();
    Clock::time_point t_first{};
    std::int64_t frames_with_state = 0;
    std::vector<double> frame_times;  // for the UI fps shown in the panel
    double fps_shown = 0;
    double upload_s = 0, scene_s = 0, panels_s = 0, swap_s = 0;  // per phase, summed
    auto fps_t0 = Clock::now();
    int fps_frames = 0;

    while (!glfwWindowShouldClose(m.window) && !m.close_requested) {
        glfwPollEvents();
        std::shared_ptr<const ViewState> s = m.latest.load();
        if (!s) {
            if (o.first_state_timeout_s > 0 &&
                std::chrono::duration<double>(Clock::now() - t_start).count() > o.first_state_timeout_s)
                throw Error("no frames arrived within " + std::to_string(static_cast<int>(o.first_state_timeout_s)) +
                            " s");
            std::this_thread::sleep_for(std::chrono::milliseconds(5));
            // keep the window responsive while waiting
            int w = 0, h = 0;
            glfwGetFramebufferSize(m.window, &w, &h);
            glViewport(0, 0, w, h);
            glClearColor(ro.background[0], ro.background[1], ro.background[2], 1);
            glClear(GL_COLOR_BUFFER_BIT);
            glfwSwapBuffers(m.window);
            continue;
        }
        if (frames_with_state == 0) t_first = Clock::now();
        if (s != shown) {
            ++summary.states_seen;
            shown = s;
        }
        if (!framed) {
            camera = Camera::framing(*s);
            framed = true;
        }
        if (auto_select) {  // follow the first occluded marker so the chart shows the gap
            for (int i = 0; i < s->marker_count() && i < static_cast<int>(s->state.size()); ++i)
                if (s->state[static_cast<size_t>(i)] == SampleState::Occluded) {
                    selected = i;
                    auto_select = false;
                    break;
                }
            if (auto_select && selected < 0 && s->marker_count() > 0) selected = 0;
        }
        if (selected >= s->marker_count()) selected = s->marker_count() > 0 ? 0 : -1;
        if (chart.marker != selected) chart.reset(selected);
        chart.add(*s);
        ro.highlight_marker = selected;

        int fb_w = 0, fb_h = 0, win_w = 0, win_h = 0;
        glfwGetFramebufferSize(m.window, &fb_w, &fb_h);
        glfwGetWindowSize(m.window, &win_w, &win_h);
        if (fb_w <= 0 || fb_h <= 0) {  // minimised
            std::this_thread::sleep_for(std::chrono::milliseconds(10));
            continue;
        }

        ImGui_ImplOpenGL3_NewFrame();
        ImGui_ImplGlfw_NewFrame();
        ImGui::NewFrame();
        ImGuiIO& io = ImGui::GetIO();

        // Camera: left drag orbits, right drag pans, wheel zooms.
        if (!io.WantCaptureMouse) {
            if (ImGui::IsMouseDragging(ImGuiMouseButton_Left)) {
                camera.yaw_deg -= io.MouseDelta.x * 0.4f;
                camera.pitch_deg = std::clamp(camera.pitch_deg + io.MouseDelta.y * 0.4f, -89.f, 89.f);
            }
            if (ImGui::IsMouseDragging(ImGuiMouseButton_Right)) {
                Eigen::Matrix4f v = camera.view();
                Eigen::Vector3f right = v.block<1, 3>(0, 0).transpose(), up = v.block<1, 3>(1, 0).transpose();
                float k = camera.distance_mm * 0.0015f;
                camera.target += (-io.MouseDelta.x * right + io.MouseDelta.y * up) * k;
            }
            if (io.MouseWheel != 0) camera.distance_mm *= std::pow(0.9f, io.MouseWheel);
        }
        if (!io.WantCaptureKeyboard) {
            if (ImGui::IsKeyPressed(GLFW_KEY_SPACE) && controller) controller->set_playing(!s->playing);
            if (ImGui::IsKeyPressed(GLFW_KEY_RIGHT) && controller) controller->step(1);
            if (ImGui::IsKeyPressed(GLFW_KEY_LEFT) && controller) controller->step(-1);
            if (ImGui::IsKeyPressed(GLFW_KEY_R, false) && controller) {
                recording_requested = !s->recording;
                controller->set_recording(recording_requested);
                summary.record_pressed = true;
            }
            if (ImGui::IsKeyPressed(GLFW_KEY_W, false)) ro.wireframe = !ro.wireframe;
            if (ImGui::IsKeyPressed(GLFW_KEY_M, false)) ro.mesh = !ro.mesh;
            if (ImGui::IsKeyPressed(GLFW_KEY_T, false)) ro.triangulation = !ro.triangulation;
            if (ImGui::IsKeyPressed(GLFW_KEY_S, false)) ro.control_surface = !ro.control_surface;
            if (ImGui::IsKeyPressed(GLFW_KEY_F, false)) camera = Camera::framing(*s);
            if (ImGui::IsKeyPressed(GLFW_KEY_ESCAPE, false)) glfwSetWindowShouldClose(m.window, GLFW_TRUE);
        }

        // 3-D scene under the panels.
        const auto t_scene = Clock::now();
        m.renderer->draw(*s, camera, fb_w, fb_h, ro);
        const auto t_panels = Clock::now();
        upload_s += m.renderer->last_upload_ms() * 1e-3;
        scene_s += std::chrono::duration<double>(t_panels - t_scene).count() - m.renderer->last_upload_ms() * 1e-3;

        // Hover label: nearest marker within 10 px of the cursor.
        if (!io.WantCaptureMouse && win_w > 0) {
            const float sx = static_cast<float>(fb_w) / static_cast<float>(win_w);
            int best = -1;
            float best_d = 10.f * sx;
            for (int i = 0; i < s->marker_count(); ++i) {
                auto p = m.renderer->project(s->markers.row(i).transpose().cast<float>());
                if (!p) continue;
                float d = std::hypot(p->x() - io.MousePos.x * sx, p->y() - io.MousePos.y * sx);
                if (d < best_d) {
                    best_d = d;
                    best = i;
                }
            }
            if (best >= 0) {
                ImGui::BeginTooltip();
                const std::string name = s->layout && best < s->layout->size() ? (*s->layout)[best].name
                                                                                : "marker " + std::to_string(best);
                ImGui::TextColored(im_color(s->state[static_cast<size_t>(best)]), "%s", name.c_str());
                ImGui::Text("%s  (%.1f, %.1f, %.1f) mm", state_name(s->state[static_cast<size_t>(best)]),
                            s->markers(best, 0), s->markers(best, 1), s->markers(best, 2));
                ImGui::EndTooltip();
                if (ImGui::IsMouseClicked(ImGuiMouseButton_Left)) selected = best;
            }
        }

        // Panels.
        const float panel_w = 330.f;
        ImGui::SetNextWindowPos(ImVec2(8, 8), ImGuiCond_Always);
        ImGui::SetNextWindowSize(ImVec2(panel_w, 0), ImGuiCond_Always);
        ImGui::Begin("Capture", nullptr, ImGuiWindowFlags_NoMove | ImGuiWindowFlags_NoResize | ImGuiWindowFlags_NoCollapse);
        const FeedStats& f = s->feed;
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
        ImGui::Text("received   %lld   dropped %lld", static_cast<long long>(f.received),
                    static_cast<long long>(f.dropped));
        ImGui::Text("UI         %6.1f fps  %dx%d", fps_shown, fb_w, fb_h);
        ImGui::Text("frame %lld   t = %.3f s", static_cast<long long>(s->frame_index), s->time_s);
        if (s->rigid_residual_mm > 0)
            ImGui::Text("rigid-fit residual %.3f mm", s->rigid_residual_mm);
        else
            ImGui::TextDisabled("rigid-fit residual: none");
        int counts[5] = {};
        for (auto st : s->state) counts[static_cast<int>(st)]++;
        ImGui::TextColored(im_color(SampleState::Measured), "%d meas", counts[1]);
        ImGui::SameLine();
        ImGui::TextColored(im_color(SampleState::Predicted), "%d pred", counts[2]);
        ImGui::SameLine();
        ImGui::TextColored(im_color(SampleState::Filled), "%d fill", counts[3]);
        ImGui::SameLine();
        ImGui::TextColored(im_color(SampleState::Rejected), "%d rej", counts[4]);
        ImGui::SameLine();
        ImGui::TextColored(im_color(SampleState::Occluded), "%d occl", counts[0]);
        if (!s->status.empty()) ImGui::TextColored(ImVec4(1, 0.7f, 0.2f, 1), "%s", s->status.c_str());
        if (!s->audio.empty()) ImGui::TextWrapped("%s", s->audio.c_str());

        ImGui::Separator();
        // Recording.
        if (controller) {
            if (ImGui::Button(s->recording ? "Stop (R)" : "Record (R)")) {
                controller->set_recording(!s->recording);
                summary.record_pressed = true;
            }
            ImGui::SameLine();
        }
        if (s->recording) {
            ImGui::TextColored(ImVec4(1, 0.15f, 0.15f, 1), "REC");
            ImGui::SameLine();
            ImGui::Text("%lld frames", static_cast<long long>(s->recorded_frames));
        } else {
            ImGui::TextDisabled("not recording");
        }
        if (!s->record_path.empty()) ImGui::TextWrapped("%s", s->record_path.c_str());

        // Playback (files only).
        if (s->frame_count > 0 && controller) {
            ImGui::Separator();
            if (ImGui::Button(s->playing ? "Pause" : "Play")) controller->set_playing(!s->playing);
            ImGui::SameLine();
            if (ImGui::Button("<")) controller->step(-1);
            ImGui::SameLine();
            if (ImGui::Button(">")) controller->step(1);
            ImGui::SameLine();
            ImGui::SetNextItemWidth(110);
            speed = static_cast<float>(s->speed);
            if (ImGui::SliderFloat("speed", &speed, 0.1f, 4.f, "%.2fx")) controller->set_speed(speed);
            long long pos = s->position, lo = 0, hi = std::max<long long>(0, s->frame_count - 1);
            ImGui::SetNextItemWidth(panel_w - 20);
            if (ImGui::SliderScalar("##timeline", ImGuiDataType_S64, &pos, &lo, &hi, "frame %lld"))
                controller->seek(pos);
        }

        ImGui::Separator();
        ImGui::Checkbox("mesh", &ro.mesh);
        ImGui::SameLine();
        ImGui::Checkbox("wire", &ro.wireframe);
        ImGui::SameLine();
        ImGui::Checkbox("markers", &ro.markers);
        ImGui::Checkbox("triangulation", &ro.triangulation);
        ImGui::SameLine();
        ImGui::Checkbox("surface (S)", &ro.control_surface);
        ImGui::SameLine();
        ImGui::Checkbox("axes", &ro.head_axes);
        ImGui::End();

        // Markers table and strip chart on the right.
        const float right_w = 300.f;
        ImGui::SetNextWindowPos(ImVec2(static_cast<float>(win_w) - right_w - 8, 8), ImGuiCond_Always);
        ImGui::SetNextWindowSize(ImVec2(right_w, static_cast<float>(win_h) * 0.55f), ImGuiCond_Always);
        ImGui::Begin("Markers", nullptr, ImGuiWindowFlags_NoMove | ImGuiWindowFlags_NoResize | ImGuiWindowFlags_NoCollapse);
        if (ImGui::BeginTable("markers", 4, ImGuiTableFlags_RowBg | ImGuiTableFlags_ScrollY | ImGuiTableFlags_SizingStretchProp)) {
            ImGui::TableSetupScrollFreeze(0, 1);
            ImGui::TableSetupColumn("marker");
            ImGui::TableSetupColumn("state");
            ImGui::TableSetupColumn("occl %");
            ImGui::TableSetupColumn("innov sd");
            ImGui::TableHeadersRow();
            for (int i = 0; i < s->marker_count() && i < static_cast<int>(s->state.size()); ++i) {
                ImGui::TableNextRow();
                ImGui::TableNextColumn();
                const std::string name = s->layout && i < s->layout->size() ? (*s->layout)[i].name : std::to_string(i);
                if (ImGui::Selectable(name.c_str(), selected == i, ImGuiSelectableFlags_SpanAllColumns)) selected = i;
                ImGui::TableNextColumn();
                ImGui::TextColored(im_color(s->state[static_cast<size_t>(i)]), "%s", state_name(s->state[static_cast<size_t>(i)]));
                ImGui::TableNextColumn();
                if (i < static_cast<int>(s->occlusion_pct.size()))
                    ImGui::Text("%.1f", s->occlusion_pct[static_cast<size_t>(i)]);
                ImGui::TableNextColumn();
                if (i < static_cast<int>(s->innovation.size()))
                    ImGui::Text("%.2f", s->innovation[static_cast<size_t>(i)]);
            }
            ImGui::EndTable();
        }
        ImGui::End();

        ImGui::SetNextWindowPos(ImVec2(static_cast<float>(win_w) - right_w - 8, static_cast<float>(win_h) * 0.55f + 16),
                                ImGuiCond_Always);
        ImGui::SetNextWindowSize(ImVec2(right_w, 0), ImGuiCond_Always);
        ImGui::Begin("Selected marker", nullptr, ImGuiWindowFlags_NoMove | ImGuiWindowFlags_NoResize | ImGuiWindowFlags_NoCollapse);
        if (selected >= 0 && selected < s->marker_count()) {
            const std::string name = s->layout && selected < s->layout->size() ? (*s->layout)[selected].name
                                                                                : std::to_string(selected);
            ImGui::TextColored(im_color(s->state[static_cast<size_t>(selected)]), "%s: %s", name.c_str(),
                               state_name(s->state[static_cast<size_t>(selected)]));
            const char* axis[] = {"x", "y", "z"};
            const std::vector<float>* data[] = {&chart.x, &chart.y, &chart.z};
            for (int k = 0; k < 3; ++k) {
                const auto& d = *data[k];
                char overlay[64];
                std::snprintf(overlay, sizeof overlay, "%s %.1f mm", axis[k], d.empty() ? 0.f : d.back());
                ImGui::PlotLines(axis[k], d.data(), static_cast<int>(d.size()), 0, overlay, FLT_MAX, FLT_MAX,
                                 ImVec2(right_w - 40, 48));
            }
        } else {
            ImGui::TextDisabled("no marker selected");
        }
        ImGui::End();

        ImGui::Render();
        const auto t_swap = Clock::now();
        panels_s += std::chrono::duration<double>(t_swap - t_panels).count();
        ImGui_ImplOpenGL3_RenderDrawData(ImGui::GetDrawData());
        ++frames_with_state;
        ++summary.ui_frames;

        // Scripted hooks, counted in frames drawn with a state.
        if (o.record_after_frames >= 0 && frames_with_state == o.record_after_frames + 1 && controller) {
            controller->set_recording(true);
            recording_requested = true;
            summary.record_pressed = true;
        }
        if (o.resize_after_frames >= 0 && frames_with_state == o.resize_after_frames + 1)
            glfwSetWindowSize(m.window, o.resize_width, o.resize_height);
        bool exit_now = false;
        if (!o.screenshot.empty() && frames_with_state == o.screenshot_after_frames + 1) {
            Image img;
            img.width = fb_w;
            img.height = fb_h;
            std::vector<std::uint8_t> raw(static_cast<size_t>(fb_w) * fb_h * 3);
            glPixelStorei(GL_PACK_ALIGNMENT, 1);
            glReadBuffer(GL_BACK);
            glReadPixels(0, 0, fb_w, fb_h, GL_RGB, GL_UNSIGNED_BYTE, raw.data());
            img.rgb.resize(raw.size());
            const size_t row = static_cast<size_t>(fb_w) * 3;
            for (int y = 0; y < fb_h; ++y)
                std::copy_n(&raw[static_cast<size_t>(fb_h - 1 - y) * row], row, &img.rgb[static_cast<size_t>(y) * row]);
            write_png(o.screenshot, img);
            summary.screenshot_written = true;
            if (!o.keep_open) exit_now = true;
        }
        if (o.exit_after_frames >= 0 && frames_with_state >= o.exit_after_frames) exit_now = true;
        glfwSwapBuffers(m.window);
        swap_s += std::chrono::duration<double>(Clock::now() - t_swap).count();
        summary.width = fb_w;
        summary.height = fb_h;

        ++fps_frames;
        double dt = std::chrono::duration<double>(Clock::now() - fps_t0).count();
        if (dt >= 0.5) {
            fps_shown = fps_frames / dt;
            fps_frames = 0;
            fps_t0 = Clock::now();
        }
        if (exit_now) break;
    }
    if (recording_requested && controller && shown && shown->recording) controller->set_recording(false);
    summary.seconds = frames_with_state > 0 ? std::chrono::duration<double>(Clock::now() - t_first).count() : 0;
    if (summary.ui_frames > 0) {
        const double k = 1e3 / static_cast<double>(summary.ui_frames);
        summary.upload_ms = upload_s * k;
        summary.scene_ms = scene_s * k;
        summary.panels_ms = panels_s * k;
        summary.swap_ms = swap_s * k;
    }
    if (summary.seconds > 0) {
        summary.ui_fps = static_cast<double>(summary.ui_frames) / summary.seconds;
        summary.state_fps = static_cast<double>(summary.states_seen) / summary.seconds;
    }
    return summary;
}

}  // namespace mofrag::viewer
