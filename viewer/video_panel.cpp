#include "viewer/video_panel.h"

#include <imgui.h>
#include "viewer/gl.h"

#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdint>
#include <cstdio>
#include <mutex>
#include <thread>

#include "core/error.h"
#include "viewer/offscreen.h"
#include "viewer/video_frames.h"

namespace mofrag::viewer {

namespace {

constexpr float kPanelWidth = 330.f;
// Decoded frames are scaled down to this before the upload: the panel is smaller, and a full
// 1080p upload every frame would cost the UI more than the panel is worth.
constexpr int kMaxTextureWidth = 640, kMaxTextureHeight = 480;

void warn(const std::string& line) { std::fprintf(stderr, "mofrag: view: reference video: %s\n", line.c_str()); }

}  // namespace

struct VideoPanel::Impl {
    std::shared_ptr<const VideoTable> table;

    // Decoder thread → UI: the newest decoded frame, under `mutex` (the UI only try-locks it).
    std::mutex mutex;
    Image ready;
    std::int64_t ready_index = -1;
    bool fresh = false;
    std::string status;              // open failure or the last frame that failed
    std::int64_t failed_index = -1;  // that frame
    bool open_failed = false;

    // UI → decoder thread.
    std::atomic<std::int64_t> wanted{-1};
    std::atomic<bool> stop{false};
    std::mutex wake_mutex;
    std::condition_variable wake;
    std::thread thread;

    // UI thread only.
    GLuint texture = 0;
    int tex_w = 0, tex_h = 0;
    Image uploaded;
    VideoPanelSummary last;
    bool ui_open_failed = false;
    std::int64_t ui_failed_index = -1;

    void decode_loop();
    void take_decoded();
    void upload();
};

void VideoPanel::Impl::decode_loop() {
    std::unique_ptr<VideoFrameReader> reader;
    try {
        reader = std::make_unique<VideoFrameReader>(table->video);
    } catch (const std::exception& e) {
        warn(e.what());
        std::lock_guard lock(mutex);
        status = e.what();
        open_failed = true;
        return;
    }
    bool warned = false;
    std::int64_t done = -1;
    Image image;
    while (!stop) {
        const std::int64_t w = wanted.load();
        if (w < 0 || w == done) {
            std::unique_lock lock(wake_mutex);
            wake.wait_for(lock, std::chrono::milliseconds(20), [&] { return stop || wanted.load() != done; });
            continue;
        }
        const bool ok = reader->read(w, image, kMaxTextureWidth, kMaxTextureHeight);
        done = w;
        std::lock_guard lock(mutex);
        if (ok) {
            std::swap(ready, image);
            ready_index = w;
            fresh = true;
            if (failed_index >= 0) {
                status.clear();
                failed_index = -1;
            }
        } else {
            status =
                "video frame " + std::to_string(w) + " of " + table->video.filename().string() + " cannot be decoded";
            failed_index = w;
            if (!warned) warn(table->video.string() + ": frame " + std::to_string(w) + " cannot be decoded");
            warned = true;
        }
    }
}

// Takes the newest decoded frame if the decoder is not holding it right now.
void VideoPanel::Impl::take_decoded() {
    std::unique_lock lock(mutex, std::try_to_lock);
    if (!lock.owns_lock()) return;
    last.status = status;
    ui_open_failed = open_failed;
    ui_failed_index = failed_index;
    if (!fresh) return;
    std::swap(uploaded, ready);
    last.video_frame = ready_index;
    fresh = false;
    lock.unlock();
    upload();
}

void VideoPanel::Impl::upload() {
    if (uploaded.width <= 0 || uploaded.height <= 0) return;
    if (!texture) {
        glGenTextures(1, &texture);
        glBindTexture(GL_TEXTURE_2D, texture);
        glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_LINEAR);
        glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
        glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
        glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
    }
    glBindTexture(GL_TEXTURE_2D, texture);
    glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
    if (uploaded.width != tex_w || uploaded.height != tex_h) {
        tex_w = uploaded.width;
        tex_h = uploaded.height;
        glTexImage2D(GL_TEXTURE_2D, 0, GL_RGB8, tex_w, tex_h, 0, GL_RGB, GL_UNSIGNED_BYTE, uploaded.rgb.data());
    } else {
        glTexSubImage2D(GL_TEXTURE_2D, 0, 0, 0, tex_w, tex_h, GL_RGB, GL_UNSIGNED_BYTE, uploaded.rgb.data());
    }
    glPixelStorei(GL_UNPACK_ALIGNMENT, 4);
    glBindTexture(GL_TEXTURE_2D, 0);
}

VideoPanel::VideoPanel(std::shared_ptr<const VideoTable> table) : impl_(std::make_unique<Impl>()) {
    MOFRAG_ASSERT(table && !table->frames.empty());
    impl_->table = std::move(table);
    impl_->last.shown = true;
    impl_->thread = std::thread([d = impl_.get()] { d->decode_loop(); });
}

VideoPanel::~VideoPanel() {
    impl_->stop = true;
    impl_->wake.notify_all();
    if (impl_->thread.joinable()) impl_->thread.join();
    if (impl_->texture) glDeleteTextures(1, &impl_->texture);
}

void VideoPanel::draw(const ViewState& s, int win_w, int win_h, float fb_scale) {
    Impl& d = *impl_;
    const VideoTable& t = *d.table;
    const std::ptrdiff_t row = t.row_for_mocap_frame(s.frame_index);
    const VideoFrameTime& r = t.frames[static_cast<size_t>(row)];
    if (d.wanted.exchange(r.video_frame) != r.video_frame) d.wake.notify_one();
    d.take_decoded();
    d.last.wanted_frame = r.video_frame;
    d.last.mocap_frame = s.frame_index;

    (void)win_w;
    ImGui::SetNextWindowPos(ImVec2(8, static_cast<float>(win_h) - 8), ImGuiCond_Always, ImVec2(0, 1));
    ImGui::SetNextWindowSize(ImVec2(kPanelWidth, 0), ImGuiCond_Always);
    ImGui::Begin("Reference video", nullptr,
                 ImGuiWindowFlags_NoMove | ImGuiWindowFlags_NoResize | ImGuiWindowFlags_NoCollapse);
    ImGui::TextWrapped("%s", t.video.filename().string().c_str());
    if (!t.format.empty()) ImGui::TextDisabled("%s", t.format.c_str());
    if (d.last.video_frame >= 0)
        ImGui::Text("video frame %lld   mocap frame %lld", static_cast<long long>(d.last.video_frame),
                    static_cast<long long>(s.frame_index));
    else
        ImGui::TextDisabled("video frame -   mocap frame %lld", static_cast<long long>(s.frame_index));
    if (d.last.video_frame >= 0 && d.last.video_frame != r.video_frame && !d.ui_open_failed) {
        ImGui::SameLine();
        ImGui::TextDisabled("(-> %lld)", static_cast<long long>(r.video_frame));
    }
    ImGui::Text("video t = %.3f s", r.time_s);
    if (!d.last.status.empty()) ImGui::TextColored(ImVec4(1, 0.7f, 0.2f, 1), "%s", d.last.status.c_str());
    d.last.x = d.last.y = d.last.width = d.last.height = 0;
    if (d.texture && d.tex_w > 0) {
        const float w = ImGui::GetContentRegionAvail().x;
        const float h = w * static_cast<float>(d.tex_h) / static_cast<float>(d.tex_w);
        ImGui::Image(reinterpret_cast<ImTextureID>(static_cast<std::intptr_t>(d.texture)), ImVec2(w, h));
        const ImVec2 a = ImGui::GetItemRectMin(), b = ImGui::GetItemRectMax();
        d.last.x = static_cast<int>(std::lround(a.x * fb_scale));
        d.last.y = static_cast<int>(std::lround(a.y * fb_scale));
        d.last.width = static_cast<int>(std::lround((b.x - a.x) * fb_scale));
        d.last.height = static_cast<int>(std::lround((b.y - a.y) * fb_scale));
    }
    ImGui::End();
}

bool VideoPanel::in_step() const {
    const Impl& d = *impl_;
    return d.ui_open_failed || d.last.video_frame == d.last.wanted_frame ||
           (d.ui_failed_index >= 0 && d.ui_failed_index == d.last.wanted_frame);
}

VideoPanelSummary VideoPanel::summary() const { return impl_->last; }

}  // namespace mofrag::viewer
