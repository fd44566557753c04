#include "viewer/video_panel.h"

#include <imgui.h>
#include "viewer/detail/gl.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdint>
#include <cstdio>
#include <mutex>
#include <thread>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include "core/error.h"
#include "viewer/offscreen.h"
#include "viewer/video_frames.h"

namespace mofrag::viewer {

namespace {

constexpr float kPanelWidth = 330.f;
// Decoded frames are scaled down to this before the upload (the panel is about 320 pixels
// wide): with a software rasteriser every upload is a copy on the UI thread, and a 720p one
// at the camera's rate cost the UI several milliseconds a frame.
constexpr int kMaxTextureWidth = 480, kMaxTextureHeight = 360;

// A decoded frame as the texture takes it: RGBA rows (Mesa stores RGB textures with four
// bytes a pixel, so RGB uploads are converted pixel by pixel on the UI thread).
struct Rgba {
    int width = 0, height = 0;
    std::vector<std::uint8_t> pixels;
    void assign(const Image& im) {
        width = im.width;
        height = im.height;
        pixels.resize(static_cast<size_t>(width) * height * 4);
        const std::uint8_t* src = im.rgb.data();
        std::uint8_t* dst = pixels.data();
        for (size_t i = 0, n = static_cast<size_t>(width) * height; i < n; ++i, src += 3, dst += 4) {
            dst[0] = src[0];
            dst[1] = src[1];
            dst[2] = src[2];
            dst[3] = 255;
        }
    }
};

// Fits width × height into the texture's limits, keeping the aspect.
void fit(int width, int height, int* w, int* h) {
    const double k = std::min({1.0, static_cast<double>(kMaxTextureWidth) / width, static_cast<double>(kMaxTextureHeight) / height});
    *w = std::max(1, static_cast<int>(std::lround(width * k)));
    *h = std::max(1, static_cast<int>(std::lround(height * k)));
}

void warn(const std::string& line) { std::fprintf(stderr, "mofrag: view: reference video: %s\n", line.c_str()); }

}  // namespace

struct LiveVideo::Impl {
    std::string source, format;
    std::atomic<bool> recording{false};
    std::atomic<std::int64_t> posted{0};
    std::mutex mutex;  // below; the UI only try-locks it
    Rgba ready;
    std::int64_t ready_sequence = -1;
    bool fresh = false;
};

LiveVideo::LiveVideo(std::string source, std::string format) : impl_(std::make_unique<Impl>()) {
    impl_->source = std::move(source);
    impl_->format = std::move(format);
}

LiveVideo::~LiveVideo() = default;

void LiveVideo::post(const std::uint8_t* bgr, int width, int height, std::int64_t sequence) noexcept {
    if (!bgr || width <= 0 || height <= 0) return;
    try {
        int w = 0, h = 0;
        fit(width, height, &w, &h);
        const cv::Mat in(height, width, CV_8UC3, const_cast<std::uint8_t*>(bgr));
        cv::Mat small;
        if (w != width || h != height) cv::resize(in, small, cv::Size(w, h), 0, 0, cv::INTER_AREA);
        else small = in;
        Rgba rgba;
        rgba.width = w;
        rgba.height = h;
        rgba.pixels.resize(static_cast<size_t>(w) * h * 4);
        cv::Mat out(h, w, CV_8UC4, rgba.pixels.data());
        cv::cvtColor(small, out, cv::COLOR_BGR2RGBA);
        std::lock_guard lock(impl_->mutex);
        std::swap(impl_->ready, rgba);
        impl_->ready_sequence = sequence;
        impl_->fresh = true;
        impl_->posted.fetch_add(1);
    } catch (...) {
        // A frame that cannot be converted is not shown.
    }
}

void LiveVideo::set_recording(bool on) noexcept { impl_->recording.store(on); }

std::int64_t LiveVideo::posted() const noexcept { return impl_->posted.load(); }

struct VideoPanel::Impl {
    std::shared_ptr<const VideoTable> table;
    std::shared_ptr<LiveVideo> live;  // instead of a table

    // Decoder thread → UI: the newest decoded frame, under `mutex` (the UI only try-locks it).
    std::mutex mutex;
    Rgba ready;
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
    struct Texture {
        GLuint id = 0;
        int width = 0, height = 0;
    };
    Texture textures[2];
    int current = 0;  // the one drawn
    Rgba uploaded;
    VideoPanelSummary last;
    bool ui_open_failed = false;
    std::int64_t ui_failed_index = -1;

    void decode_loop();
    void take_decoded();
    void take_live();
    void upload();
    void draw_image(float fb_scale);
};

// Takes the camera's newest frame if the poster is not holding it right now.
void VideoPanel::Impl::take_live() {
    LiveVideo::Impl& l = *live->impl_;
    std::unique_lock lock(l.mutex, std::try_to_lock);
    if (!lock.owns_lock() || !l.fresh) return;
    std::swap(uploaded, l.ready);
    last.video_frame = l.ready_sequence;
    l.fresh = false;
    lock.unlock();
    upload();
}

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
    Rgba rgba;
    while (!stop) {
        const std::int64_t w = wanted.load();
        if (w < 0 || w == done) {
            std::unique_lock lock(wake_mutex);
            wake.wait_for(lock, std::chrono::milliseconds(20), [&] { return stop || wanted.load() != done; });
            continue;
        }
        bool ok = false;
        try {  // nothing may leave this thread
            ok = reader->read(w, image, kMaxTextureWidth, kMaxTextureHeight);
            if (ok) rgba.assign(image);
        } catch (const std::exception&) {
            ok = false;
        }
        done = w;
        std::lock_guard lock(mutex);
        if (ok) {
            std::swap(ready, rgba);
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

// Into the texture the last frame did not draw, then drawn from it: with a software
// rasteriser, changing a texture that a frame still being rasterised reads waits for that frame.
void VideoPanel::Impl::upload() {
    if (uploaded.width <= 0 || uploaded.height <= 0) return;
    Texture& t = textures[1 - current];
    if (!t.id) {
        glGenTextures(1, &t.id);
        glBindTexture(GL_TEXTURE_2D, t.id);
        glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_LINEAR);
        glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
        glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
        glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
    }
    glBindTexture(GL_TEXTURE_2D, t.id);
    if (uploaded.width != t.width || uploaded.height != t.height) {
        t.width = uploaded.width;
        t.height = uploaded.height;
        glTexImage2D(GL_TEXTURE_2D, 0, GL_RGBA8, t.width, t.height, 0, GL_RGBA, GL_UNSIGNED_BYTE,
                     uploaded.pixels.data());
    } else {
        glTexSubImage2D(GL_TEXTURE_2D, 0, 0, 0, t.width, t.height, GL_RGBA, GL_UNSIGNED_BYTE, uploaded.pixels.data());
    }
    glBindTexture(GL_TEXTURE_2D, 0);
    current = 1 - current;
}

VideoPanel::VideoPanel(std::shared_ptr<const VideoTable> table, bool background) : impl_(std::make_unique<Impl>()) {
    MOFRAG_ASSERT(table && !table->frames.empty());
    impl_->table = std::move(table);
    impl_->last.shown = true;
    impl_->thread = std::thread([d = impl_.get(), background] {
        // Below the UI and the rasteriser: when the machine is busy the video may lag (the
        // panel shows the frame it is decoding towards), the face should not.
        if (background) ::setpriority(PRIO_PROCESS, static_cast<id_t>(::syscall(SYS_gettid)), 10);
        d->decode_loop();
    });
}

VideoPanel::VideoPanel(std::shared_ptr<LiveVideo> live) : impl_(std::make_unique<Impl>()) {
    MOFRAG_ASSERT(live);
    impl_->live = std::move(live);
    impl_->last.shown = true;
}

VideoPanel::~VideoPanel() {
    impl_->stop = true;
    impl_->wake.notify_all();
    if (impl_->thread.joinable()) impl_->thread.join();
    for (auto& t : impl_->textures)
        if (t.id) glDeleteTextures(1, &t.id);
}

// The texture drawn (full panel width), and where it landed on the framebuffer.
void VideoPanel::Impl::draw_image(float fb_scale) {
    last.x = last.y = last.width = last.height = 0;
    const Texture& tex = textures[current];
    if (!tex.id || tex.width <= 0) return;
    const float w = ImGui::GetContentRegionAvail().x;
    const float h = w * static_cast<float>(tex.height) / static_cast<float>(tex.width);
    ImGui::Image(reinterpret_cast<ImTextureID>(static_cast<std::intptr_t>(tex.id)), ImVec2(w, h));
    const ImVec2 a = ImGui::GetItemRectMin(), b = ImGui::GetItemRectMax();
    last.x = static_cast<int>(std::lround(a.x * fb_scale));
    last.y = static_cast<int>(std::lround(a.y * fb_scale));
    last.width = static_cast<int>(std::lround((b.x - a.x) * fb_scale));
    last.height = static_cast<int>(std::lround((b.y - a.y) * fb_scale));
}

void VideoPanel::draw(const ViewState& s, int win_w, int win_h, float fb_scale) {
    Impl& d = *impl_;
    if (d.live) {
        d.take_live();
        d.last.mocap_frame = s.frame_index;
        d.last.wanted_frame = d.last.video_frame;
        const LiveVideo::Impl& l = *d.live->impl_;
        ImGui::SetNextWindowPos(ImVec2(8, static_cast<float>(win_h) - 8), ImGuiCond_Always, ImVec2(0, 1));
        ImGui::SetNextWindowSize(ImVec2(kPanelWidth, 0), ImGuiCond_Always);
        ImGui::Begin("Reference video", nullptr,
                     ImGuiWindowFlags_NoMove | ImGuiWindowFlags_NoResize | ImGuiWindowFlags_NoCollapse);
        ImGui::TextWrapped("live: %s", l.source.c_str());
        if (!l.format.empty()) {  // wrapped: a camera's line is long
            ImGui::PushStyleColor(ImGuiCol_Text, ImGui::GetStyleColorVec4(ImGuiCol_TextDisabled));
            ImGui::TextWrapped("%s", l.format.c_str());
            ImGui::PopStyleColor();
        }
        if (d.last.video_frame >= 0)
            ImGui::Text("camera frame %lld%s", static_cast<long long>(d.last.video_frame),
                        l.recording.load() ? "   recording" : "");
        else
            ImGui::TextDisabled("waiting for the camera");
        d.draw_image(fb_scale);
        ImGui::End();
        return;
    }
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
    if (!d.last.status.empty()) {  // wrapped: it holds a path
        ImGui::PushStyleColor(ImGuiCol_Text, ImVec4(1, 0.7f, 0.2f, 1));
        ImGui::TextWrapped("%s", d.last.status.c_str());
        ImGui::PopStyleColor();
    }
    d.draw_image(fb_scale);
    ImGui::End();
}

bool VideoPanel::in_step() const {
    const Impl& d = *impl_;
    if (d.live) return d.last.video_frame >= 0;
    return d.ui_open_failed || d.last.video_frame == d.last.wanted_frame ||
           (d.ui_failed_index >= 0 && d.ui_failed_index == d.last.wanted_frame);
}

VideoPanelSummary VideoPanel::summary() const { return impl_->last; }

}  // namespace mofrag::viewer
