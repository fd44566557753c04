#include "viewer/offscreen.h"

#include "viewer/detail/gl.h"  // before GLFW: GL prototypes
#define GLFW_INCLUDE_NONE
#include <GLFW/glfw3.h>
#include <stb_image_write.h>

#include <cstdlib>
#include <cstring>

#include "core/error.h"
#include "viewer/detail/egl_context.h"
#include "viewer/detail/glfw_context.h"

namespace mofrag::viewer {

void write_png(const std::filesystem::path& path, const Image& image) {
    if (image.width <= 0 || image.height <= 0 ||
        image.rgb.size() != static_cast<size_t>(image.width) * image.height * 3)
        throw Error("write_png: image buffer does not match its " + std::to_string(image.width) + "×" +
                    std::to_string(image.height) + " size");
    if (path.has_parent_path()) {
        std::error_code ec;
        std::filesystem::create_directories(path.parent_path(), ec);
    }
    if (!stbi_write_png(path.c_str(), image.width, image.height, 3, image.rgb.data(), image.width * 3))
        throw IoError(path, "cannot write PNG");
}

bool display_available(std::string* why) {
    try {
        detail::acquire_glfw();
        detail::release_glfw();
        return true;
    } catch (const Error& e) {
        if (why) *why = e.what();
        return false;
    }
}

namespace {

bool display_set() {
    const char* x = std::getenv("DISPLAY");
    const char* w = std::getenv("WAYLAND_DISPLAY");
    return (x && *x) || (w && *w);
}

}  // namespace

struct OffscreenRenderer::Impl {
    // Exactly one of the two holds the context.
    GLFWwindow* window = nullptr;
    std::unique_ptr<detail::EglContext> egl;
    int width = 0, height = 0;
    GLuint msaa_fbo = 0, msaa_color = 0, msaa_depth = 0, fbo = 0, color = 0;
    std::unique_ptr<Renderer> renderer;
    std::vector<std::uint8_t> flipped;

    void make_current() {
        if (window)
            glfwMakeContextCurrent(window);
        else
            egl->make_current();
    }
    void open_context();
    void close_context();
    bool make_framebuffers();
    void delete_framebuffers();
};

// A hidden GLFW window where a display can be opened (the same GLX / Wayland path as the
// monitor), otherwise EGL's surfaceless platform, which needs no window system at all.
void OffscreenRenderer::Impl::open_context() {
    std::string why_not_glfw;
    if (display_set()) {
        try {
            detail::acquire_glfw();
            try {
                window = detail::create_gl_window(64, 64, "mofrag render", false);
            } catch (...) {
                detail::release_glfw();
                throw;
            }
            glfwMakeContextCurrent(window);
            return;
        } catch (const Error& e) {
            why_not_glfw = e.what();
        }
    }
    try {
        egl = std::make_unique<detail::EglContext>();
    } catch (const Error& e) {
        if (why_not_glfw.empty()) throw Error(std::string("no display and no EGL for off-screen OpenGL: ") + e.what());
        throw Error("no OpenGL context for off-screen rendering: " + why_not_glfw + "; " + e.what());
    }
}

void OffscreenRenderer::Impl::close_context() {
    if (window) {
        glfwDestroyWindow(window);
        window = nullptr;
        detail::release_glfw();
    }
    egl.reset();
}

// A 4× (or the driver's maximum) multisampled target, resolved into a single-sample one
// that is read back. False if the driver cannot make them.
bool OffscreenRenderer::Impl::make_framebuffers() {
    GLint max_samples = 0;
    glGetIntegerv(GL_MAX_SAMPLES, &max_samples);
    const GLsizei samples = std::min<GLint>(4, max_samples);
    glGenRenderbuffers(1, &msaa_color);
    glBindRenderbuffer(GL_RENDERBUFFER, msaa_color);
    glRenderbufferStorageMultisample(GL_RENDERBUFFER, samples, GL_RGBA8, width, height);
    glGenRenderbuffers(1, &msaa_depth);
    glBindRenderbuffer(GL_RENDERBUFFER, msaa_depth);
    glRenderbufferStorageMultisample(GL_RENDERBUFFER, samples, GL_DEPTH_COMPONENT24, width, height);
    glGenFramebuffers(1, &msaa_fbo);
    glBindFramebuffer(GL_FRAMEBUFFER, msaa_fbo);
    glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, msaa_color);
    glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, msaa_depth);
    const GLenum status = glCheckFramebufferStatus(GL_FRAMEBUFFER);
    glGenRenderbuffers(1, &color);
    glBindRenderbuffer(GL_RENDERBUFFER, color);
    glRenderbufferStorage(GL_RENDERBUFFER, GL_RGBA8, width, height);
    glGenFramebuffers(1, &fbo);
    glBindFramebuffer(GL_FRAMEBUFFER, fbo);
    glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, color);
    const GLenum status2 = glCheckFramebufferStatus(GL_FRAMEBUFFER);
    return status == GL_FRAMEBUFFER_COMPLETE && status2 == GL_FRAMEBUFFER_COMPLETE;
}

void OffscreenRenderer::Impl::delete_framebuffers() {
    GLuint fbos[] = {msaa_fbo, fbo};
    glDeleteFramebuffers(2, fbos);
    GLuint rbs[] = {msaa_color, msaa_depth, color};
    glDeleteRenderbuffers(3, rbs);
}

OffscreenRenderer::OffscreenRenderer(int width, int height) : impl_(std::make_unique<Impl>()) {
    if (width < 1 || height < 1 || width > 8192 || height > 8192)
        throw UsageError("image size " + std::to_string(width) + "x" + std::to_string(height) +
                         " is out of range (1..8192)");
    Impl& m = *impl_;
    m.width = width;
    m.height = height;
    m.open_context();
    if (!m.make_framebuffers()) {
        m.delete_framebuffers();
        m.close_context();
        throw Error("the OpenGL driver cannot make a " + std::to_string(width) + "x" + std::to_string(height) +
                    " off-screen framebuffer");
    }
    try {
        m.renderer = std::make_unique<Renderer>();
    } catch (...) {
        m.delete_framebuffers();
        m.close_context();
        throw;
    }
}

OffscreenRenderer::~OffscreenRenderer() {
    Impl& m = *impl_;
    try {
        m.make_current();
    } catch (const Error&) {  // nothing left to release into; the context goes anyway
    }
    m.renderer.reset();
    m.delete_framebuffers();
    m.close_context();
}

int OffscreenRenderer::width() const { return impl_->width; }
int OffscreenRenderer::height() const { return impl_->height; }

std::string OffscreenRenderer::gl_renderer() const {
    impl_->make_current();
    const auto* s = reinterpret_cast<const char*>(glGetString(GL_RENDERER));
    return s ? s : "";
}

bool OffscreenRenderer::headless() const { return impl_->egl != nullptr; }

Image OffscreenRenderer::render(const ViewState& s, const Camera& camera, const RenderOptions& options) {
    Image out;
    render(s, camera, options, out);
    return out;
}

void OffscreenRenderer::render(const ViewState& s, const Camera& camera, const RenderOptions& options, Image& out) {
    Impl& m = *impl_;
    m.make_current();
    glBindFramebuffer(GL_FRAMEBUFFER, m.msaa_fbo);
    m.renderer->draw(s, camera, m.width, m.height, options);
    glBindFramebuffer(GL_READ_FRAMEBUFFER, m.msaa_fbo);
    glBindFramebuffer(GL_DRAW_FRAMEBUFFER, m.fbo);
    glBlitFramebuffer(0, 0, m.width, m.height, 0, 0, m.width, m.height, GL_COLOR_BUFFER_BIT, GL_NEAREST);
    glBindFramebuffer(GL_READ_FRAMEBUFFER, m.fbo);
    glPixelStorei(GL_PACK_ALIGNMENT, 1);
    const size_t row = static_cast<size_t>(m.width) * 3;
    m.flipped.resize(row * m.height);
    glReadPixels(0, 0, m.width, m.height, GL_RGB, GL_UNSIGNED_BYTE, m.flipped.data());
    glBindFramebuffer(GL_FRAMEBUFFER, 0);
    out.width = m.width;
    out.height = m.height;
    out.rgb.resize(row * m.height);
    for (int y = 0; y < m.height; ++y)  // GL rows start at the bottom
        std::memcpy(&out.rgb[static_cast<size_t>(y) * row], &m.flipped[static_cast<size_t>(m.height - 1 - y) * row], row);
}

}  // namespace mofrag::viewer
