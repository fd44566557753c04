#pragma once
// Generated reference videos whose frames show their own index, and their frame-time tables:
// ground truth for the reference video panel and `render --side-by-side-video`.
//
// The code: a 4 × 4 grid of blocks over the whole frame. The top two rows are the index's 8
// bits (bit b at row b / 4, column b % 4; white = 1, black = 0), the bottom two rows their
// complements, so every frame is half white and a block read wrongly (or a black, missing
// image) does not pass for a frame. Solid blocks survive MJPEG / MPEG-4 / H.264 compression
// and scaling.
#include <opencv2/core.hpp>
#include <opencv2/videoio.hpp>

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <string>

#include "core/video_table.h"
#include "viewer/offscreen.h"

namespace mofrag::test {

constexpr int kCodeFrames = 256;  // indices 0..255

/// Writes `frames` (≤ 256) coded frames of width × height at `fps`: MJPG in .avi, MPEG-4
/// part 2 in .mp4. Returns false when OpenCV cannot write the file.
inline bool write_coded_video(const std::filesystem::path& path, int frames, int width = 320, int height = 240,
                              double fps = 30) {
    const int fourcc = path.extension() == ".mp4" ? cv::VideoWriter::fourcc('m', 'p', '4', 'v')
                                                  : cv::VideoWriter::fourcc('M', 'J', 'P', 'G');
    cv::VideoWriter w(path.string(), cv::CAP_FFMPEG, fourcc, fps, cv::Size(width, height));
    if (!w.isOpened()) return false;
    for (int i = 0; i < frames; ++i) {
        cv::Mat m(height, width, CV_8UC3, cv::Scalar(0, 0, 0));
        for (int b = 0; b < 8; ++b) {
            const bool one = (i >> b) & 1;
            const int c = b % 4, r = b / 4;
            auto block = [&](int row) {
                return cv::Rect(c * width / 4, row * height / 4, (c + 1) * width / 4 - c * width / 4,
                                (row + 1) * height / 4 - row * height / 4);
            };
            m(block(one ? r : r + 2)).setTo(cv::Scalar(255, 255, 255));
        }
        w.write(m);
    }
    w.release();
    return true;
}

/// The index shown in the rectangle [x, x + w) × [y, y + h) of `im`, or -1 when the
/// rectangle does not hold a code (a block and its complement not clearly opposite).
inline int read_code(const viewer::Image& im, int x, int y, int w, int h) {
    if (w < 8 || h < 8 || x < 0 || y < 0 || x + w > im.width || y + h > im.height) return -1;
    // Mean grey of the middle half of block (c, r).
    auto mean = [&](int c, int r) {
        const int x0 = x + c * w / 4 + w / 16, x1 = x + (c + 1) * w / 4 - w / 16;
        const int y0 = y + r * h / 4 + h / 16, y1 = y + (r + 1) * h / 4 - h / 16;
        double s = 0;
        int n = 0;
        for (int yy = y0; yy < y1; ++yy)
            for (int xx = x0; xx < x1; ++xx) {
                const auto* p = im.pixel(xx, yy);
                s += (p[0] + p[1] + p[2]) / 3.0;
                ++n;
            }
        return n ? s / n : 0.0;
    };
    int v = 0;
    for (int b = 0; b < 8; ++b) {
        const double bit = mean(b % 4, b / 4), complement = mean(b % 4, b / 4 + 2);
        if (std::abs(bit - complement) < 100) return -1;
        if (bit > complement) v |= 1 << b;
    }
    return v;
}

/// The frame-time table of a `frames`-frame video at `fps` beside a take at `mocap_rate_hz`
/// whose first frame is `first_frame`: video frame i shows take frame
/// first_frame + offset + i · mocap_rate_hz / fps (rounded down), at its time.
inline VideoTable coded_table(const std::filesystem::path& video, int frames, double fps, double mocap_rate_hz,
                              std::int64_t first_frame, std::int64_t offset) {
    VideoTable t;
    t.video = video;
    t.source = "/dev/video0";
    t.format = "MJPEG 320x240 @ 30 fps";
    t.width = 320;
    t.height = 240;
    t.fps_nominal = fps;
    t.frames_captured = t.frames_written = frames;
    t.mocap_rate_hz = mocap_rate_hz;
    t.mocap_first_frame = first_frame;
    for (int i = 0; i < frames; ++i) {
        const auto step = static_cast<std::int64_t>(std::floor(i * mocap_rate_hz / fps + 1e-9));
        t.frames.push_back({i, static_cast<double>(offset + step) / mocap_rate_hz, first_frame + offset + step});
    }
    return t;
}

}  // namespace mofrag::test
