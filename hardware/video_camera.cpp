// A V4L2 camera through libv4l2: format negotiation, memory-mapped streaming, driver time
// stamps, MJPEG / YUYV decoding to BGR.
#include <fcntl.h>
#include <libv4l2.h>
#include <linux/videodev2.h>
#include <poll.h>
#include <sys/mman.h>
#include <sys/ioctl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <vector>

#include "core/error.h"
#include "hardware/video.h"

namespace mofrag::hardware {

namespace {

std::string fourcc_name(std::uint32_t f) {
    std::string s;
    for (int k = 0; k < 4; ++k) {
        const char c = static_cast<char>((f >> (8 * k)) & 0xff);
        if (c != ' ' && c != 0) s += c;
    }
    return s;
}

// libv4l2 retries nothing itself: an ioctl interrupted by a signal is repeated.
int vioctl(int fd, unsigned long request, void* arg) {
    int r;
    do r = v4l2_ioctl(fd, request, arg);
    while (r < 0 && errno == EINTR);
    return r;
}

std::string udev_hint(const std::string& device) {
    const auto name = std::filesystem::path(device).filename().string();
    return "add the user to the 'video' group (sudo usermod -aG video $USER, then log in again) or add the udev rule "
           "'SUBSYSTEM==\"video4linux\", KERNEL==\"" +
           name + "\", MODE=\"0660\", GROUP=\"video\"' to /etc/udev/rules.d/70-mofrag-camera.rules";
}

[[noreturn]] void fail_errno(const std::string& device, const std::string& what, int err) {
    if (err == EBUSY) throw IoError(device, "busy: another program is using the camera (" + what + ")");
    if (err == EACCES || err == EPERM) throw IoError(device, "permission denied; " + udev_hint(device));
    if (err == ENODEV || err == ENXIO) throw IoError(device, "no such device (unplugged?) (" + what + ")");
    throw IoError(device, what + ": " + std::strerror(err));
}

struct FormatOffer {
    std::uint32_t pixelformat = 0;
    bool emulated = false;
    std::vector<std::pair<int, int>> sizes;  // discrete sizes; empty: any (stepwise) or unknown
};

std::vector<std::pair<int, int>> offered_sizes(int fd, std::uint32_t pixelformat) {
    std::vector<std::pair<int, int>> out;
    v4l2_frmsizeenum fs{};
    fs.pixel_format = pixelformat;
    for (fs.index = 0; vioctl(fd, VIDIOC_ENUM_FRAMESIZES, &fs) == 0; ++fs.index) {
        if (fs.type != V4L2_FRMSIZE_TYPE_DISCRETE) return {};
        out.emplace_back(static_cast<int>(fs.discrete.width), static_cast<int>(fs.discrete.height));
    }
    return out;
}

bool offers(const FormatOffer& f, int w, int h) {
    if (w == 0 || f.sizes.empty()) return true;
    for (const auto& s : f.sizes)
        if (s.first == w && s.second == h) return true;
    return false;
}

class CameraSource final : public VideoSource {
public:
    CameraSource(const std::string& device, const Clock& clock, const VideoMode& mode);
    ~CameraSource() override;

    const VideoSourceInfo& info() const override { return info_; }
    void start() override;
    bool next(VideoFrame* out, double timeout_s) override;
    void stop() override;
    bool finished() const override { return failed_; }
    std::int64_t lost() const override { return lost_; }
    std::string error() const override { return error_; }

private:
    void negotiate(const VideoMode& mode, const std::string& card);
    bool decode(const std::uint8_t* data, std::size_t size, VideoFrame* out);

    std::string device_;
    const Clock& clock_;
    int fd_ = -1;
    VideoSourceInfo info_;
    std::uint32_t pixelformat_ = 0;
    std::uint32_t bytesperline_ = 0;
    struct Buffer {
        void* start = MAP_FAILED;
        std::size_t length = 0;
    };
    std::vector<Buffer> buffers_;
    bool streaming_ = false, failed_ = false, stopped_once_ = false;
    std::int64_t lost_ = 0, last_sequence_ = -1;
    std::string error_;
    cv::Mat decoded_;
};

CameraSource::CameraSource(const std::string& device, const Clock& clock, const VideoMode& mode)
    : device_(device), clock_(clock) {
    struct stat st {};
    if (::stat(device.c_str(), &st) != 0) {
        if (errno == ENOENT) throw IoError(device, "no such video device (`mofrag devices` lists the cameras here)");
        fail_errno(device, "cannot look at it", errno);
    }
    if (!S_ISCHR(st.st_mode)) throw IoError(device, "not a video capture device (not a device node)");
    // Opened and queried without libv4l2 first: it prints its own complaints about anything
    // that is not a V4L2 node, and the user should see one line.
    const int raw = ::open(device.c_str(), O_RDWR | O_NONBLOCK | O_CLOEXEC);
    if (raw < 0) fail_errno(device, "cannot open", errno);
    v4l2_capability cap{};
    int r;
    do r = ::ioctl(raw, VIDIOC_QUERYCAP, &cap);
    while (r < 0 && errno == EINTR);
    if (r < 0) {
        const int err = errno;
        ::close(raw);
        throw IoError(device, std::string("not a video capture device (not a V4L2 node: ") + std::strerror(err) + ")");
    }
    const auto* card_bytes = reinterpret_cast<const char*>(cap.card);
    const std::string card(card_bytes, strnlen(card_bytes, sizeof cap.card));  // not terminated when it fills the field
    const std::uint32_t caps = (cap.capabilities & V4L2_CAP_DEVICE_CAPS) ? cap.device_caps : cap.capabilities;
    if (!(caps & V4L2_CAP_VIDEO_CAPTURE)) {
        ::close(raw);
        throw IoError(device, "not a video capture device (" + card + ": this node has no capture stream; try another /dev/video*)");
    }
    if (!(caps & V4L2_CAP_STREAMING)) {
        ::close(raw);
        throw IoError(device, "not a video capture device mofrag can use (" + card + ": no streaming I/O)");
    }
    fd_ = v4l2_fd_open(raw, 0);
    if (fd_ < 0) {
        const int err = errno;
        ::close(raw);
        fail_errno(device, "libv4l2 cannot use it", err);
    }
    try {
        negotiate(mode, card);
    } catch (...) {
        for (auto& b : buffers_)
            if (b.start != MAP_FAILED) v4l2_munmap(b.start, b.length);
        v4l2_close(fd_);
        throw;
    }
}

void CameraSource::negotiate(const VideoMode& mode, const std::string& card) {
    std::vector<FormatOffer> formats;
    v4l2_fmtdesc fd{};
    fd.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    for (fd.index = 0; vioctl(fd_, VIDIOC_ENUM_FMT, &fd) == 0; ++fd.index)
        formats.push_back({fd.pixelformat, (fd.flags & V4L2_FMT_FLAG_EMULATED) != 0, offered_sizes(fd_, fd.pixelformat)});
    // MJPEG keeps USB bandwidth low at large sizes; YUYV is what every UVC camera offers.
    // Native formats only: libv4l2's emulated ones are converted on the CPU from something else.
    const FormatOffer* chosen = nullptr;
    for (std::uint32_t want : {V4L2_PIX_FMT_MJPEG, V4L2_PIX_FMT_JPEG, V4L2_PIX_FMT_YUYV}) {
        for (const auto& f : formats)
            if (f.pixelformat == want && !f.emulated && offers(f, mode.width, mode.height)) {
                chosen = &f;
                break;
            }
        if (chosen) break;
    }
    if (!chosen) {
        std::string offered;
        for (const auto& f : formats) {
            if (f.emulated) continue;
            if (!offered.empty()) offered += ", ";
            offered += fourcc_name(f.pixelformat);
            if (mode.width > 0 && !f.sizes.empty()) {
                offered += " (";
                for (std::size_t k = 0; k < f.sizes.size(); ++k) {
                    if (k) offered += ' ';
                    offered += std::to_string(f.sizes[k].first);
                    offered += 'x';
                    offered += std::to_string(f.sizes[k].second);
                }
                offered += ")";
            }
        }
        if (offered.empty()) offered = "none";
        const std::string what = mode.width > 0 ? "MJPEG or YUYV at " + std::to_string(mode.width) + "x" +
                                                      std::to_string(mode.height)
                                                : "MJPEG or YUYV";
        throw IoError(device_, "no supported format: mofrag needs " + what + "; " + card + " offers " + offered);
    }
    pixelformat_ = chosen->pixelformat;

    v4l2_format fmt{};
    fmt.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    if (vioctl(fd_, VIDIOC_G_FMT, &fmt) < 0) fail_errno(device_, "VIDIOC_G_FMT", errno);
    if (mode.width > 0) {
        fmt.fmt.pix.width = static_cast<std::uint32_t>(mode.width);
        fmt.fmt.pix.height = static_cast<std::uint32_t>(mode.height);
    }
    fmt.fmt.pix.pixelformat = pixelformat_;
    fmt.fmt.pix.field = V4L2_FIELD_ANY;
    if (vioctl(fd_, VIDIOC_S_FMT, &fmt) < 0) fail_errno(device_, "VIDIOC_S_FMT", errno);
    if (fmt.fmt.pix.pixelformat != pixelformat_)
        throw IoError(device_, "no supported format: the driver gave " + fourcc_name(fmt.fmt.pix.pixelformat) +
                                   " when asked for " + fourcc_name(pixelformat_));
    const int w = static_cast<int>(fmt.fmt.pix.width), h = static_cast<int>(fmt.fmt.pix.height);
    if (mode.width > 0 && (w != mode.width || h != mode.height))
        throw IoError(device_, std::to_string(mode.width) + "x" + std::to_string(mode.height) + " is not offered in " +
                                   fourcc_name(pixelformat_) + " (the driver gives " + std::to_string(w) + "x" +
                                   std::to_string(h) + ")");
    if (w <= 0 || h <= 0) throw IoError(device_, "the driver reports an empty frame size");
    bytesperline_ = fmt.fmt.pix.bytesperline ? fmt.fmt.pix.bytesperline : static_cast<std::uint32_t>(w * 2);

    v4l2_streamparm parm{};
    parm.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    double fps = 0;
    const bool parm_ok = vioctl(fd_, VIDIOC_G_PARM, &parm) == 0;
    if (mode.fps > 0) {
        if (!parm_ok || !(parm.parm.capture.capability & V4L2_CAP_TIMEPERFRAME))
            throw IoError(device_, "cannot set the frame rate (the driver has no frame interval control); leave @FPS out");
        parm.parm.capture.timeperframe.numerator = 1000;
        parm.parm.capture.timeperframe.denominator = static_cast<std::uint32_t>(std::lround(mode.fps * 1000));
        if (vioctl(fd_, VIDIOC_S_PARM, &parm) < 0) fail_errno(device_, "VIDIOC_S_PARM", errno);
    }
    if (parm_ok && parm.parm.capture.timeperframe.numerator > 0)
        fps = static_cast<double>(parm.parm.capture.timeperframe.denominator) / parm.parm.capture.timeperframe.numerator;
    if (mode.fps > 0 && std::abs(fps - mode.fps) > 0.01 * mode.fps) {
        char b[64];
        std::snprintf(b, sizeof b, "%g", fps);
        throw IoError(device_, fourcc_name(pixelformat_) + " " + std::to_string(w) + "x" + std::to_string(h) +
                                   " does not run at " + std::to_string(std::lround(mode.fps)) + " fps (the camera gives " +
                                   b + " fps)");
    }

    v4l2_requestbuffers req{};
    req.count = 4;
    req.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    req.memory = V4L2_MEMORY_MMAP;
    if (vioctl(fd_, VIDIOC_REQBUFS, &req) < 0) fail_errno(device_, "VIDIOC_REQBUFS", errno);
    if (req.count < 2) throw IoError(device_, "the driver gave " + std::to_string(req.count) + " buffer(s); streaming needs 2");
    bool monotonic = true;
    buffers_.resize(req.count);
    for (std::uint32_t i = 0; i < req.count; ++i) {
        v4l2_buffer b{};
        b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
        b.memory = V4L2_MEMORY_MMAP;
        b.index = i;
        if (vioctl(fd_, VIDIOC_QUERYBUF, &b) < 0) fail_errno(device_, "VIDIOC_QUERYBUF", errno);
        monotonic = monotonic && (b.flags & V4L2_BUF_FLAG_TIMESTAMP_MASK) == V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC;
        void* p = v4l2_mmap(nullptr, b.length, PROT_READ | PROT_WRITE, MAP_SHARED, fd_, b.m.offset);
        if (p == MAP_FAILED) fail_errno(device_, "mmap", errno);
        buffers_[i] = {p, b.length};
    }
    for (std::uint32_t i = 0; i < req.count; ++i) {
        v4l2_buffer b{};
        b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
        b.memory = V4L2_MEMORY_MMAP;
        b.index = i;
        if (vioctl(fd_, VIDIOC_QBUF, &b) < 0) fail_errno(device_, "VIDIOC_QBUF", errno);
    }
    const bool steady_clock = clock_.at_steady(std::chrono::steady_clock::now()).has_value();
    info_.source = device_;
    info_.width = w;
    info_.height = h;
    info_.fps = fps;
    info_.device_timestamps = monotonic && steady_clock;
    char rate[32];
    if (fps > 0)
        std::snprintf(rate, sizeof rate, "%g fps", fps);
    else
        std::snprintf(rate, sizeof rate, "rate unknown");
    info_.format = device_ + " (" + card + "): " + fourcc_name(pixelformat_) + " " + std::to_string(w) + "x" +
                   std::to_string(h) + " at " + rate + ", " + std::to_string(req.count) + " mmap buffers, " +
                   (info_.device_timestamps ? "driver time stamps (monotonic)"
                    : monotonic            ? "stamped on dequeue (the clock is not steady time)"
                                           : "stamped on dequeue (the driver's time stamps are not monotonic)");
}

CameraSource::~CameraSource() {
    stop();
    for (auto& b : buffers_)
        if (b.start != MAP_FAILED) v4l2_munmap(b.start, b.length);
    if (fd_ >= 0) v4l2_close(fd_);
}

void CameraSource::start() {
    if (streaming_ || failed_) return;
    if (stopped_once_) {
        // STREAMOFF handed every buffer back; the driver needs them queued again.
        for (std::uint32_t i = 0; i < buffers_.size(); ++i) {
            v4l2_buffer b{};
            b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
            b.memory = V4L2_MEMORY_MMAP;
            b.index = i;
            if (vioctl(fd_, VIDIOC_QBUF, &b) < 0) fail_errno(device_, "VIDIOC_QBUF", errno);
        }
    }
    v4l2_buf_type type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    if (vioctl(fd_, VIDIOC_STREAMON, &type) < 0) fail_errno(device_, "VIDIOC_STREAMON", errno);
    streaming_ = true;
}

void CameraSource::stop() {
    if (!streaming_) return;
    v4l2_buf_type type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    vioctl(fd_, VIDIOC_STREAMOFF, &type);
    streaming_ = false;
    stopped_once_ = true;
}

bool CameraSource::decode(const std::uint8_t* data, std::size_t size, VideoFrame* out) {
    const int w = info_.width, h = info_.height;
    out->width = w;
    out->height = h;
    out->bgr.resize(static_cast<std::size_t>(w) * h * 3);
    cv::Mat dst(h, w, CV_8UC3, out->bgr.data());
    if (pixelformat_ == V4L2_PIX_FMT_YUYV) {
        if (size < static_cast<std::size_t>(bytesperline_) * h) return false;
        const cv::Mat src(h, w, CV_8UC2, const_cast<std::uint8_t*>(data), bytesperline_);
        cv::cvtColor(src, dst, cv::COLOR_YUV2BGR_YUYV);
        return true;
    }
    const cv::Mat bytes(1, static_cast<int>(size), CV_8UC1, const_cast<std::uint8_t*>(data));
    decoded_ = cv::imdecode(bytes, cv::IMREAD_COLOR);
    if (decoded_.empty()) return false;
    if (decoded_.cols != w || decoded_.rows != h)
        cv::resize(decoded_, dst, dst.size());
    else
        decoded_.copyTo(dst);
    return true;
}

bool CameraSource::next(VideoFrame* out, double timeout_s) {
    if (failed_ || !streaming_) return false;
    pollfd pf{fd_, POLLIN, 0};
    const int r = ::poll(&pf, 1, static_cast<int>(std::max(0.0, timeout_s) * 1000));
    if (r <= 0) return false;
    v4l2_buffer b{};
    b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    b.memory = V4L2_MEMORY_MMAP;
    if (vioctl(fd_, VIDIOC_DQBUF, &b) < 0) {
        if (errno == EAGAIN) return false;
        failed_ = true;
        error_ = device_ + ": the camera stopped delivering (" + std::strerror(errno) + "; unplugged?)";
        return false;
    }
    const double dequeued_s = clock_.now_s();
    bool ok = !(b.flags & V4L2_BUF_FLAG_ERROR) && b.index < buffers_.size();
    if (ok) {
        // The driver's stamp is the capture time; CLOCK_MONOTONIC is steady_clock's clock.
        if (info_.device_timestamps &&
            (b.flags & V4L2_BUF_FLAG_TIMESTAMP_MASK) == V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC) {
            const auto since_boot = std::chrono::seconds(b.timestamp.tv_sec) + std::chrono::microseconds(b.timestamp.tv_usec);
            const std::chrono::steady_clock::time_point t(
                std::chrono::duration_cast<std::chrono::steady_clock::duration>(since_boot));
            out->time_s = clock_.at_steady(t).value_or(dequeued_s);
        } else {
            out->time_s = dequeued_s;
        }
        const auto seq = static_cast<std::int64_t>(b.sequence);
        if (last_sequence_ >= 0 && seq > last_sequence_ + 1) lost_ += seq - last_sequence_ - 1;
        last_sequence_ = seq;
        out->sequence = seq;
        ok = decode(static_cast<const std::uint8_t*>(buffers_[b.index].start), b.bytesused, out);
    }
    if (!ok) ++lost_;
    if (vioctl(fd_, VIDIOC_QBUF, &b) < 0) {
        failed_ = true;
        error_ = device_ + ": cannot requeue a buffer (" + std::strerror(errno) + ")";
    }
    return ok;
}

}  // namespace

std::unique_ptr<VideoSource> open_camera(const std::string& device, const Clock& clock, const VideoMode& mode) {
    return std::make_unique<CameraSource>(device, clock, mode);
}

}  // namespace mofrag::hardware
