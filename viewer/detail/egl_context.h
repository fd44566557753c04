#pragma once
#include <memory>

namespace mofrag::viewer::detail {

/// An OpenGL 3.3 core context with no window system at all: EGL on Mesa's surfaceless
/// platform (llvmpipe, or a GPU's render node where Mesa finds one). It has no default
/// framebuffer: draw into framebuffer objects. Throws mofrag::Error with a one-line reason
/// if EGL, the platform or the context is missing. Use from one thread.
class EglContext {
public:
    EglContext();
    ~EglContext();
    EglContext(const EglContext&) = delete;
    EglContext& operator=(const EglContext&) = delete;
    /// Makes the context current on the calling thread.
    void make_current();

private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

}  // namespace mofrag::viewer::detail
