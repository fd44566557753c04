// The video recorder: capture thread → bounded queue → encoder thread (OpenCV VideoWriter).
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <condition_variable>
#include <cstring>
#include <deque>
#include <mutex>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>
#include <thread>

#include "core/error.h"
#include "hardware/video.h"

namespace mofrag::hardware {

void quiet_video_libraries();  // video_file.cpp

bool VideoRecorderOptions::valid(std::string* why) const {
    if (queue_frames < 1 || queue_frames > 4096) {
        if (why) *why = "the video queue must hold 1 to 4096 frames";
        return false;
    }
    return true;
}

struct VideoRecorder::Impl {
    VideoSource& source;
    VideoRecorderOptions options;
    std::filesystem::path file;
    std::string note, encoder;
    double fps = 0;
    cv::Size size;
    cv::VideoWriter writer;
    std::thread capture_thread, encoder_thread;
    std::atomic<bool> stopping{false};
    bool started = false, stopped = false;

    mutable std::mutex mutex;  // guards everything below
    std::condition_variable wake;
    std::deque<VideoFrame> queue;
    std::vector<VideoFrame> spare;  // buffers the encoder is done with, for the capture thread
    bool capture_ended = false;
    std::int64_t captured = 0, written = 0, dropped = 0;
    std::vector<double> times;
    std::string encoder_error;

    Impl(VideoSource& s, VideoRecorderOptions o) : source(s), options(std::move(o)) {}
    void capture_loop();
    void encoder_loop();
};

void VideoRecorder::Impl::capture_loop() {
    VideoFrame frame;
    while (!stopping.load()) {
        if (!source.next(&frame, 0.05)) {
            if (source.finished()) break;
            continue;
        }
        if (options.on_frame) {
            try {
                options.on_frame(frame);
            } catch (...) {
                // A live view that fails does not stop the recording.
            }
        }
        std::lock_guard lock(mutex);
        ++captured;
        // The encoder is behind: this frame is dropped (its buffer reused), the capture goes on.
        if (queue.size() >= static_cast<std::size_t>(options.queue_frames)) {
            ++dropped;
            continue;
        }
        queue.push_back(std::move(frame));
        if (!spare.empty()) {
            frame = std::move(spare.back());
            spare.pop_back();
        } else {
            frame = VideoFrame{};
        }
        wake.notify_one();
    }
    std::lock_guard lock(mutex);
    capture_ended = true;
    wake.notify_all();
}

void VideoRecorder::Impl::encoder_loop() {
    cv::Mat resized;
    std::int64_t n = 0;
    for (;;) {
        VideoFrame f;
        {
            std::unique_lock lock(mutex);
            wake.wait(lock, [&] { return !queue.empty() || capture_ended; });
            if (queue.empty()) break;
            f = std::move(queue.front());
            queue.pop_front();
        }
        if (options.before_write) options.before_write(n);
        bool ok = true;
        try {
            const cv::Mat m(f.height, f.width, CV_8UC3, f.bgr.data());
            if (m.size() == size) {
                writer.write(m);
            } else {
                cv::resize(m, resized, size);
                writer.write(resized);
            }
        } catch (const cv::Exception& e) {
            ok = false;
            std::lock_guard lock(mutex);
            if (encoder_error.empty()) encoder_error = file.string() + ": the encoder failed: " + e.err;
        }
        std::lock_guard lock(mutex);
        if (!ok) {
            ++dropped;
            continue;
        }
        ++n;
        ++written;
        times.push_back(f.time_s);
        if (spare.size() < 4) spare.push_back(std::move(f));
    }
}

VideoRecorder::VideoRecorder(VideoSource& source, const std::filesystem::path& path, VideoRecorderOptions options)
    : impl_(std::make_unique<Impl>(source, std::move(options))) {
    std::string why;
    if (!impl_->options.valid(&why)) throw UsageError(why);
    namespace fs = std::filesystem;
    const fs::path folder = path.parent_path().empty() ? fs::path(".") : path.parent_path();
    std::error_code ec;
    if (!fs::is_directory(folder, ec)) throw IoError(path, "cannot write the video: no such folder");
    if (::access(folder.c_str(), W_OK) != 0)
        throw IoError(path, std::string("cannot write the video: ") + std::strerror(errno));
    const auto& info = source.info();
    Impl& m = *impl_;
    m.fps = info.fps > 0 ? info.fps : 30;
    m.size = cv::Size(info.width, info.height);
    if (m.size.width <= 0 || m.size.height <= 0) throw IoError(path, "the video source reports no frame size");
    quiet_video_libraries();
    m.file = path;
    if (m.writer.open(path.string(), cv::CAP_FFMPEG, cv::VideoWriter::fourcc('m', 'p', '4', 'v'), m.fps, m.size, true)) {
        m.encoder = "mp4v (MPEG-4 Part 2) in MP4";
        return;
    }
    // Some FFmpeg builds cannot write MPEG-4 into MP4; Motion JPEG in AVI needs nothing extra.
    fs::path avi = path;
    avi.replace_extension(".avi");
    if (m.writer.open(avi.string(), cv::CAP_FFMPEG, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), m.fps, m.size, true) ||
        m.writer.open(avi.string(), cv::CAP_OPENCV_MJPEG, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), m.fps, m.size, true)) {
        m.file = avi;
        m.encoder = "MJPG (Motion JPEG) in AVI";
        m.note = path.string() + ": cannot write MP4 ('mp4v') here; writing Motion JPEG to " + avi.string() + " instead";
        return;
    }
    throw IoError(path, "cannot open a video encoder (neither MP4 'mp4v' nor AVI 'MJPG')");
}

VideoRecorder::~VideoRecorder() { stop(); }

void VideoRecorder::start() {
    Impl& m = *impl_;
    if (m.started) return;
    m.source.start();
    m.started = true;
    m.capture_thread = std::thread([&m] { m.capture_loop(); });
    m.encoder_thread = std::thread([&m] { m.encoder_loop(); });
}

void VideoRecorder::stop() {
    Impl& m = *impl_;
    if (m.stopped) return;
    m.stopped = true;
    m.stopping = true;
    if (m.capture_thread.joinable()) m.capture_thread.join();
    m.source.stop();
    {
        std::lock_guard lock(m.mutex);
        m.capture_ended = true;
        m.wake.notify_all();
    }
    if (m.encoder_thread.joinable()) m.encoder_thread.join();
    m.writer.release();
    if (m.written == 0) {
        std::error_code ec;
        std::filesystem::remove(m.file, ec);
    }
}

VideoRecordResult VideoRecorder::result() const {
    const Impl& m = *impl_;
    std::lock_guard lock(m.mutex);
    VideoRecordResult r;
    r.file = m.written > 0 ? m.file : std::filesystem::path();
    r.source = m.source.info();
    r.encoder = m.encoder;
    r.fps = m.fps;
    r.frames_captured = m.captured;
    r.frames_written = m.written;
    r.frames_dropped = m.dropped;
    r.times_s = m.times;
    if (m.stopped) {
        r.frames_lost = m.source.lost();
        r.error = m.source.error();
        if (r.error.empty()) r.error = m.encoder_error;
    }
    return r;
}

VideoRecordProgress VideoRecorder::progress() const {
    const Impl& m = *impl_;
    std::lock_guard lock(m.mutex);
    return {m.captured, m.written, m.dropped, m.capture_ended};
}

const std::filesystem::path& VideoRecorder::file() const { return impl_->file; }
const std::string& VideoRecorder::note() const { return impl_->note; }

}  // namespace mofrag::hardware
