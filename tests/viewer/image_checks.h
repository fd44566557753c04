#pragma once
// Pixel checks shared by the viewer tests.
#include <array>
#include <cmath>
#include <cstdint>
#include <filesystem>

#include <stb_image.h>

#include "viewer/offscreen.h"
#include "viewer/renderer.h"

namespace mofrag::test {

/// A PNG (a screenshot, a render) as RGB; empty (width 0) when it cannot be read.
inline viewer::Image load_png(const std::filesystem::path& p) {
    int w = 0, h = 0, n = 0;
    unsigned char* data = stbi_load(p.c_str(), &w, &h, &n, 3);
    viewer::Image im;
    if (!data) return im;
    im.width = w;
    im.height = h;
    im.rgb.assign(data, data + static_cast<size_t>(w) * h * 3);
    stbi_image_free(data);
    return im;
}

/// Variance of the grey level over the rectangle [x0, x1) × [y0, y1).
inline double grey_variance(const viewer::Image& im, int x0, int y0, int x1, int y1) {
    double s = 0, s2 = 0;
    int n = 0;
    for (int y = y0; y < y1; ++y)
        for (int x = x0; x < x1; ++x) {
            const auto* p = im.pixel(x, y);
            double g = (p[0] + p[1] + p[2]) / 3.0;
            s += g;
            s2 += g * g;
            ++n;
        }
    if (n == 0) return 0;
    double m = s / n;
    return s2 / n - m * m;
}

/// Pixels whose colour direction (chromaticity) is within `tol` of `rgb`'s and that are
/// bright enough to be a shaded marker (markers are shaded, so their brightness varies).
inline int pixels_like(const viewer::Image& im, const std::array<float, 3>& rgb, double tol = 0.06) {
    double ts = rgb[0] + rgb[1] + rgb[2];
    int n = 0;
    for (int y = 0; y < im.height; ++y)
        for (int x = 0; x < im.width; ++x) {
            const auto* p = im.pixel(x, y);
            double s = p[0] + p[1] + p[2];
            if (s < 90) continue;
            double d = 0;
            for (int k = 0; k < 3; ++k) d = std::max(d, std::abs(p[k] / s - rgb[static_cast<size_t>(k)] / ts));
            if (d < tol) ++n;
        }
    return n;
}

}  // namespace mofrag::test
