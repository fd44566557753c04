#pragma once
#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "viewer/renderer.h"
#include "viewer/view_state.h"

namespace mofrag::viewer {

/// An 8-bit RGB image, rows top to bottom, width × height × 3 bytes.
struct Image {
    int width = 0;
    int height = 0;
    std::vector<std::uint8_t> rgb;
    const std::uint8_t* pixel(int x, int y) const { return &rgb[(static_cast<size_t>(y) * width + x) * 3]; }
};

/// Writes `image` as a PNG. Throws IoError.
void write_png(const std::filesystem::path& path, const Image& image);

/// True if a window system is reachable (X11 or Wayland display that GLFW can open);
/// otherwise false and `why` holds one line saying what is missing.
bool display_available(std::string* why);

/// Renders ViewStates into images without showing a window: an OpenGL 3.3 core context and
/// a 4× multisampled framebuffer. The context is a hidden GLFW window's when a display is
/// set and can be opened, otherwise EGL's on Mesa's surfaceless platform (no X server or
/// Xvfb needed). Throws mofrag::Error with a one-line reason if neither works. Use from one
/// thread (the main thread).
class OffscreenRenderer {
public:
    /// width, height: output size, pixels (1..8192).
    OffscreenRenderer(int width, int height);
    ~OffscreenRenderer();
    OffscreenRenderer(const OffscreenRenderer&) = delete;
    OffscreenRenderer& operator=(const OffscreenRenderer&) = delete;

    /// Draws `s` and reads the pixels back.
    Image render(const ViewState& s, const Camera& camera, const RenderOptions& options);
    /// Same into `out` (reuses its storage).
    void render(const ViewState& s, const Camera& camera, const RenderOptions& options, Image& out);
    int width() const;
    int height() const;
    /// GL_RENDERER string of the context (e.g. "llvmpipe (LLVM 15.0.6, 256 bits)").
    std::string gl_renderer() const;
    /// True when the context is EGL's surfaceless one (no window system), false for a
    /// hidden window's.
    bool headless() const;

private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

}  // namespace mofrag::viewer
