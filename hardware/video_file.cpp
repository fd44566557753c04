// A video file played as a camera (OpenCV VideoCapture, FFmpeg backend), and the choice
// between a camera and a file for `--video`.
#include <stdlib.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <opencv2/core.hpp>
#include <opencv2/core/utils/logger.hpp>
#include <opencv2/videoio.hpp>
#include <thread>

#include "core/error.h"
#include "hardware/video.h"

namespace mofrag::hardware {

void quiet_video_libraries() {
    // OpenCV and FFmpeg print their own complaints about a file they cannot read or write; the
    // user gets mofrag's one line instead. OpenCV reads FFmpeg's level from the environment
    // once, when its FFmpeg backend starts (a level the user set is kept).
    ::setenv("OPENCV_FFMPEG_LOGLEVEL", "-8", 0);  // AV_LOG_QUIET
    cv::utils::logging::setLogLevel(cv::utils::logging::LOG_LEVEL_SILENT);
}

namespace {

class FileSource final : public VideoSource {
public:
    FileSource(const std::filesystem::path& path, const Clock& clock);
    const VideoSourceInfo& info() const override { return info_; }
    void start() override;
    bool next(VideoFrame* out, double timeout_s) override;
    void stop() override { started_ = false; }
    bool finished() const override { return ended_; }
    std::int64_t lost() const override { return lost_; }
    std::string error() const override { return ""; }

private:
    bool read_ahead();      // decodes the next frame into ahead_
    bool read_retrieved();  // decodes the frame grab() found into ahead_

    const Clock& clock_;
    cv::VideoCapture capture_;
    VideoSourceInfo info_;
    cv::Mat ahead_;               // the next frame, decoded before its time comes
    bool have_ahead_ = false;
    std::int64_t ahead_index_ = 0;  // its index in the file
    bool started_ = false, ended_ = false;
    double start_s_ = 0;
    std::int64_t lost_ = 0;
};

FileSource::FileSource(const std::filesystem::path& path, const Clock& clock) : clock_(clock) {
    namespace fs = std::filesystem;
    std::error_code ec;
    const auto st = fs::status(path, ec);
    if (!fs::exists(st)) throw IoError(path, "no such video file");
    if (fs::is_directory(st)) throw IoError(path, "is a folder, not a video file");
    if (::access(path.c_str(), R_OK) != 0) throw IoError(path, std::string("cannot read: ") + std::strerror(errno));
    quiet_video_libraries();
    if (!capture_.open(path.string(), cv::CAP_FFMPEG))
        throw IoError(path, "not a video file OpenCV can read (FFmpeg found no video stream)");
    if (!read_ahead()) throw IoError(path, "holds no video frame that can be decoded");
    double fps = capture_.get(cv::CAP_PROP_FPS);
    const bool rate_known = std::isfinite(fps) && fps > 0 && fps < 1000;
    if (!rate_known) fps = 30;
    const int fourcc = static_cast<int>(capture_.get(cv::CAP_PROP_FOURCC));
    std::string codec;
    for (int k = 0; k < 4; ++k) {
        const char c = static_cast<char>((fourcc >> (8 * k)) & 0xff);
        if (c > ' ' && c < 127) codec += c;
    }
    info_.source = path.string();
    info_.width = ahead_.cols;
    info_.height = ahead_.rows;
    info_.fps = fps;
    info_.device_timestamps = false;
    char line[96];
    std::snprintf(line, sizeof line, "%dx%d at %g fps%s", ahead_.cols, ahead_.rows, fps,
                  rate_known ? "" : " (the file gives no rate)");
    info_.format = path.string() + ": video file" + (codec.empty() ? "" : " (" + codec + ")") + ", " + line +
                   ", played on the clock and stamped on delivery";
}

bool FileSource::read_ahead() {
    have_ahead_ = false;
    return capture_.grab() && read_retrieved();
}

bool FileSource::read_retrieved() {
    have_ahead_ = capture_.retrieve(ahead_) && !ahead_.empty() && ahead_.type() == CV_8UC3;
    return have_ahead_;
}

void FileSource::start() {
    if (started_ || ended_) return;
    started_ = true;
    // Started again after a stop (the next take of a session): the file goes on from where it
    // was, its next frame due now, as a camera's stream goes on.
    start_s_ = clock_.now_s() - static_cast<double>(ahead_index_) / info_.fps;
}

bool FileSource::next(VideoFrame* out, double timeout_s) {
    if (!started_ || ended_) return false;
    if (!have_ahead_) {
        ended_ = true;
        return false;
    }
    const double period = 1.0 / info_.fps;
    double now = clock_.now_s();
    // Like a camera: a frame whose time has passed by a whole period while nobody asked for
    // one is gone. The reader gets the newest frame that is due.
    bool skipped = false;
    while (now >= start_s_ + static_cast<double>(ahead_index_ + 1) * period) {
        ++lost_;
        ++ahead_index_;
        skipped = true;
        if (!capture_.grab()) {
            have_ahead_ = false;
            ended_ = true;
            return false;
        }
        now = clock_.now_s();
    }
    if (skipped && !read_retrieved()) {
        ended_ = true;
        return false;
    }
    const double due = start_s_ + static_cast<double>(ahead_index_) * period;
    if (now < due) {
        const double wait = std::min(due - now, std::max(0.0, timeout_s));
        std::this_thread::sleep_for(std::chrono::duration<double>(wait));
        now = clock_.now_s();
        if (now < due) return false;
    }
    out->width = ahead_.cols;
    out->height = ahead_.rows;
    out->bgr.assign(ahead_.data, ahead_.data + ahead_.total() * ahead_.elemSize());
    out->time_s = now;
    out->sequence = ahead_index_;
    ++ahead_index_;
    read_ahead();
    return true;
}

}  // namespace

std::unique_ptr<VideoSource> open_video_file(const std::filesystem::path& path, const Clock& clock) {
    return std::make_unique<FileSource>(path, clock);
}

std::unique_ptr<VideoSource> open_video_source(const std::string& spec, const Clock& clock, const VideoMode& mode) {
    if (spec.empty()) throw UsageError("--video needs a camera (/dev/videoN) or a video file");
    if (spec.rfind("/dev/", 0) == 0) return open_camera(spec, clock, mode);
    if (mode.width > 0 || mode.fps > 0)
        throw UsageError("--video-size is for cameras; a video file plays at its own size and rate");
    return open_video_file(spec, clock);
}

VideoMode parse_video_mode(std::string_view spec) {
    auto bad = [&] {
        return UsageError("--video-size: '" + std::string(spec) + "' is not WxH@FPS, WxH or @FPS (e.g. 1280x720@30)");
    };
    VideoMode m;
    const std::string s(spec);
    const auto at = s.find('@');
    const std::string size = s.substr(0, at);
    if (!size.empty()) {
        const auto x = size.find('x');
        if (x == std::string::npos) throw bad();
        try {
            std::size_t n1 = 0, n2 = 0;
            m.width = std::stoi(size.substr(0, x), &n1);
            m.height = std::stoi(size.substr(x + 1), &n2);
            if (n1 != x || n2 != size.size() - x - 1) throw bad();
        } catch (const std::logic_error&) {
            throw bad();
        }
        if (m.width <= 0 || m.height <= 0 || m.width > 16384 || m.height > 16384) throw bad();
    }
    if (at != std::string::npos) {
        const std::string rate = s.substr(at + 1);
        try {
            std::size_t n = 0;
            m.fps = std::stod(rate, &n);
            if (n != rate.size()) throw bad();
        } catch (const std::logic_error&) {
            throw bad();
        }
        if (!(m.fps > 0) || m.fps > 1000) throw bad();
    } else if (size.empty()) {
        throw bad();
    }
    return m;
}

}  // namespace mofrag::hardware
