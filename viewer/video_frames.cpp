#include "viewer/video_frames.h"

#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>

#include "core/error.h"

namespace mofrag::viewer {

namespace fs = std::filesystem;

namespace {

// Forward jumps up to this many frames are decoded through rather than sought: cheaper than
// a seek (which decodes from the previous key frame) for the small jumps of normal playback.
constexpr std::int64_t kMaxSkip = 12;

// FFmpeg prints its own diagnostics ("moov atom not found", several lines per bad file) from
// inside OpenCV; the caller reports one line of its own. And it decodes on as many threads as
// there are cores, which would take them from the monitor's (software) rasteriser: one decoder
// thread keeps up with a camera's 30 or 60 fps. OpenCV reads these variables when it opens a
// file; values the user set are kept.
void configure_ffmpeg() {
    ::setenv("OPENCV_FFMPEG_LOGLEVEL", "-8", 0);
    ::setenv("OPENCV_FFMPEG_THREADS", "1", 0);
}

void to_image(const cv::Mat& bgr, Image& out) {
    out.width = bgr.cols;
    out.height = bgr.rows;
    out.rgb.resize(static_cast<size_t>(bgr.cols) * bgr.rows * 3);
    cv::Mat rgb(bgr.rows, bgr.cols, CV_8UC3, out.rgb.data());
    if (bgr.channels() == 1)
        cv::cvtColor(bgr, rgb, cv::COLOR_GRAY2RGB);
    else
        cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
}

}  // namespace

struct VideoFrameReader::Impl {
    fs::path path;
    cv::VideoCapture capture;
    std::int64_t next = 0;  // index of the frame the next read() of the capture returns
    int width = 0, height = 0;
    std::int64_t frame_count = 0;
    cv::Mat frame, scaled;

    // The decoded frame `index` in `frame`. OpenCV's exceptions (a corrupt packet can raise
    // one) are a frame that cannot be decoded.
    bool decode(std::int64_t index) {
        try {
            return decode_or_throw(index);
        } catch (const cv::Exception&) {
            next = -1;
            return false;
        }
    }
    bool decode_or_throw(std::int64_t index) {
        if (index < 0) return false;
        if (next < 0 || index < next || index - next > kMaxSkip) {
            if (!capture.set(cv::CAP_PROP_POS_FRAMES, static_cast<double>(index))) return false;
            next = index;
        }
        while (next < index) {
            if (!capture.grab()) {
                next = -1;
                return false;
            }
            ++next;
        }
        if (!capture.read(frame) || frame.empty()) {
            next = -1;  // unknown: seek next time
            return false;
        }
        ++next;
        return frame.type() == CV_8UC3 || frame.type() == CV_8UC1;
    }
};

VideoFrameReader::VideoFrameReader(const fs::path& path) : impl_(std::make_unique<Impl>()) {
    impl_->path = path;
    std::error_code ec;
    if (!fs::exists(path, ec)) throw IoError(path, "no such file");
    if (fs::is_directory(path, ec)) throw IoError(path, "is a folder, expected a video file");
    configure_ffmpeg();
    bool opened = false;
    try {
        opened = impl_->capture.open(path.string(), cv::CAP_FFMPEG);
    } catch (const cv::Exception&) {  // its message is several lines; ours is one
    }
    if (!opened) throw IoError(path, "cannot be read as a video");
    if (!impl_->decode(0)) throw IoError(path, "has no decodable video frame");
    impl_->width = impl_->frame.cols;
    impl_->height = impl_->frame.rows;
    const double n = impl_->capture.get(cv::CAP_PROP_FRAME_COUNT);
    impl_->frame_count = n > 0 && std::isfinite(n) ? static_cast<std::int64_t>(n) : 0;
}

VideoFrameReader::~VideoFrameReader() = default;

bool VideoFrameReader::read(std::int64_t index, Image& out, int max_width, int max_height) {
    Impl& d = *impl_;
    if (!d.decode(index)) return false;
    double k = 1;
    if (max_width > 0) k = std::min(k, static_cast<double>(max_width) / d.frame.cols);
    if (max_height > 0) k = std::min(k, static_cast<double>(max_height) / d.frame.rows);
    if (k < 1) {
        const cv::Size size(std::max(1, static_cast<int>(std::lround(d.frame.cols * k))),
                            std::max(1, static_cast<int>(std::lround(d.frame.rows * k))));
        // Bilinear: area averaging costs ten times more and runs on OpenCV's worker pool,
        // whose threads would take the cores of the monitor's software rasteriser.
        cv::resize(d.frame, d.scaled, size, 0, 0, cv::INTER_LINEAR);
        to_image(d.scaled, out);
    } else {
        to_image(d.frame, out);
    }
    return true;
}

bool VideoFrameReader::read_letterboxed(std::int64_t index, int width, int height, Image& out) {
    Impl& d = *impl_;
    if (width <= 0 || height <= 0 || !d.decode(index)) return false;
    const double k = std::min(static_cast<double>(width) / d.frame.cols, static_cast<double>(height) / d.frame.rows);
    const int w = std::clamp(static_cast<int>(std::lround(d.frame.cols * k)), 1, width);
    const int h = std::clamp(static_cast<int>(std::lround(d.frame.rows * k)), 1, height);
    cv::resize(d.frame, d.scaled, cv::Size(w, h), 0, 0, k < 1 ? cv::INTER_AREA : cv::INTER_LINEAR);
    out.width = width;
    out.height = height;
    out.rgb.assign(static_cast<size_t>(width) * height * 3, 0);
    cv::Mat canvas(height, width, CV_8UC3, out.rgb.data());
    cv::Mat inner = canvas(cv::Rect((width - w) / 2, (height - h) / 2, w, h));
    if (d.scaled.channels() == 1)
        cv::cvtColor(d.scaled, inner, cv::COLOR_GRAY2RGB);
    else
        cv::cvtColor(d.scaled, inner, cv::COLOR_BGR2RGB);
    return true;
}

int VideoFrameReader::width() const { return impl_->width; }
int VideoFrameReader::height() const { return impl_->height; }
std::int64_t VideoFrameReader::frame_count() const { return impl_->frame_count; }
const fs::path& VideoFrameReader::path() const { return impl_->path; }

}  // namespace mofrag::viewer
