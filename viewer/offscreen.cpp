#include "viewer/offscreen.h"

#include "viewer/gl.h"  // before GLFW: GL prototypes
#define GLFW_INCLUDE_NONE
#include <GLFW/glfw3.h>
#include <stb_image_write.h>

#include <cstring>

#include "core/error.h"
#include "viewer/gl.h"
#include "viewer/glfw_context.h"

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

struct OffscreenRenderer::Impl {
    GLFWwindow* window = nullptr;
    int width = 0, height = 0;
    GLuint msaa_fbo = 0, msaa_color = 0, msaa_depth = 0, fbo = 0, color = 0;
    std::unique_ptr<Renderer> renderer;
    std::vector<std::uint8_t> flipped;
};

OffscreenRenderer::OffscreenRenderer(int width, int height) : impl_(std::make_unique<Impl>()) {
    if (width < 1 || height < 1 || width > 8192 || height > 8192)
        throw UsageError("image size " + std::to_string(width) + "x" + std::to_string(height) +
                         " is out of range (1..8192)");
    detail::acquire_glfw();
    Impl& m = *impl_;
    m.width = width;
    m.height = height;
    try {
        m.window = detail::create_gl_window(64, 64, "mofrag render", false);
    } catch (...) {
        detail::release_glfw();
        throw;
    }
    glfwMakeContextCurrent(m.window);
    GLint max_samples = 0;
    glGetIntegerv(GL_MAX_SAMPLES, &max_samples);
    const GLsizei samples = std::min<GLint>(4, max_samples);
    glGenRenderbuffers(1, &m.msaa_color);
    glBindRenderbuffer(GL_RENDERBUFFER, m.msaa_color);
    glRenderbufferStorageMultisample(GL_RENDERBUFFER, samples, GL_RGBA8, width, height);
    glGenRenderbuffers(1, &m.msaa_depth);
    glBindRenderbuffer(GL_RENDERBUFFER, m.msaa_depth);
    glRenderbufferStorageMultisample(GL_RENDERBUFFER, samples, GL_DEPTH_COMPONENT24, width, height);
    glGenFramebuffers(1, &m.msaa_fbo);
    glBindFramebuffer(GL_FRAMEBUFFER, m.msaa_fbo);
    glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, m.msaa_color);
    glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, m.msaa_depth);
    GLenum status = glCheckFramebufferStatus(GL_FRAMEBUFFER);
    glGenRenderbuffers(1, &m.color);
    glBindRenderbuffer(GL_RENDERBUFFER, m.color);
    glRenderbufferStorage(GL_RENDERBUFFER, GL_RGBA8, width, height);
    glGenFramebuffers(1, &m.fbo);
    glBindFramebuffer(GL_FRAMEBUFFER, m.fbo);
    glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, m.color);
    GLenum status2 = glCheckFramebufferStatus(GL_FRAMEBUFFER);
    if (status != GL_FRAMEBUFFER_COMPLETE || status2 != GL_FRAMEBUFFER_COMPLETE) {
        glfwDestroyWindow(m.window);
        detail::release_glfw();
        throw Error("the OpenGL driver cannot make a " + std::to_string(width) + "x" + std::to_string(height) +
                    " off-screen framebuffer");
    }
    m.renderer = std::make_unique<Renderer>();
}

OffscreenRenderer::~OffscreenRenderer() {
    Impl& m = *impl_;
    glfwMakeContextCurrent(m.window);
    m.renderer.reset();
    GLuint fbos[] = {m.msaa_fbo, m.fbo};
    glDeleteFramebuffers(2, fbos);
    GLuint rbs[] = {m.msaa_color, m.msaa_depth, m.color};
    glDeleteRenderbuffers(3, rbs);
    glfwDestroyWindow(m.window);
    detail::release_glfw();
}

int OffscreenRenderer::width() const { return impl_->width; }
int OffscreenRenderer::height() const { return impl_->height; }

std::string OffscreenRenderer::gl_renderer() const {
    glfwMakeContextCurrent(impl_->window);
    const auto* s = reinterpret_cast<const char*>(glGetString(GL_RENDERER));
    return s ? s : "";
}

Image OffscreenRenderer::render(const ViewState& s, const Camera& camera, const RenderOptions& options) {
    Image out;
    render(s, camera, options, out);
    return out;
}

void OffscreenRenderer::render(const ViewState& s, const Camera& camera, const RenderOptions& options, Image& out) {
    Impl& m = *impl_;
    glfwMakeContextCurrent(m.window);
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
