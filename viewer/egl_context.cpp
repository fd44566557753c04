#include "viewer/detail/egl_context.h"

#include <EGL/egl.h>
#include <EGL/eglext.h>

#include <cstdio>
#include <cstring>
#include <mutex>
#include <string>

#include "core/error.h"
#include "viewer/detail/gl.h"

namespace mofrag::viewer::detail {

namespace {

bool has_extension(const char* list, const char* name) {
    if (!list) return false;
    const size_t n = std::strlen(name);
    for (const char* p = list; (p = std::strstr(p, name)) != nullptr; p += n)
        if ((p == list || p[-1] == ' ') && (p[n] == ' ' || p[n] == '\0')) return true;
    return false;
}

std::string egl_error() {
    char hex[16];
    std::snprintf(hex, sizeof hex, "0x%04x", static_cast<unsigned>(eglGetError()));
    return std::string("EGL error ") + hex;
}

// eglTerminate is not reference counted, and every context of the process lives on the one
// surfaceless display: initialise it once, terminate it after its last user.
std::mutex g_mutex;
int g_users = 0;
EGLDisplay g_display = EGL_NO_DISPLAY;

EGLDisplay acquire_display() {
    std::lock_guard lock(g_mutex);
    if (g_users > 0) {
        ++g_users;
        return g_display;
    }
    const char* client = eglQueryString(EGL_NO_DISPLAY, EGL_EXTENSIONS);
    if (!has_extension(client, "EGL_MESA_platform_surfaceless"))
        throw Error("off-screen OpenGL without a display needs EGL's surfaceless platform (Mesa's libEGL, "
                    "Debian package libegl-mesa0), which is not available");
    EGLDisplay d = eglGetPlatformDisplay(EGL_PLATFORM_SURFACELESS_MESA, EGL_DEFAULT_DISPLAY, nullptr);
    EGLint major = 0, minor = 0;
    if (d == EGL_NO_DISPLAY || !eglInitialize(d, &major, &minor))
        throw Error("cannot open EGL's surfaceless display (" + egl_error() + ")");
    if (!has_extension(eglQueryString(d, EGL_EXTENSIONS), "EGL_KHR_surfaceless_context")) {
        eglTerminate(d);
        throw Error("the EGL driver cannot make a context current without a surface");
    }
    g_display = d;
    g_users = 1;
    return d;
}

void release_display() {
    std::lock_guard lock(g_mutex);
    if (g_users > 0 && --g_users == 0) {
        eglTerminate(g_display);
        eglReleaseThread();
        g_display = EGL_NO_DISPLAY;
    }
}

// The context renders into framebuffer objects only, so any config that can make desktop
// OpenGL contexts will do; none at all where the driver allows it.
EGLConfig context_config(EGLDisplay d) {
    if (has_extension(eglQueryString(d, EGL_EXTENSIONS), "EGL_KHR_no_config_context")) return EGL_NO_CONFIG_KHR;
    const EGLint attributes[] = {EGL_RENDERABLE_TYPE, EGL_OPENGL_BIT, EGL_NONE};
    EGLConfig config = nullptr;
    EGLint n = 0;
    if (!eglChooseConfig(d, attributes, &config, 1, &n) || n < 1)
        throw Error("the EGL driver offers no configuration for desktop OpenGL");
    return config;
}

}  // namespace

struct EglContext::Impl {
    EGLDisplay display = EGL_NO_DISPLAY;
    EGLContext context = EGL_NO_CONTEXT;
};

EglContext::EglContext() : impl_(std::make_unique<Impl>()) {
    Impl& m = *impl_;
    m.display = acquire_display();
    try {
        if (!eglBindAPI(EGL_OPENGL_API)) throw Error("the EGL driver has no desktop OpenGL (" + egl_error() + ")");
        const EGLint attributes[] = {EGL_CONTEXT_MAJOR_VERSION, 3,
                                     EGL_CONTEXT_MINOR_VERSION, 3,
                                     EGL_CONTEXT_OPENGL_PROFILE_MASK, EGL_CONTEXT_OPENGL_CORE_PROFILE_BIT,
                                     EGL_CONTEXT_OPENGL_FORWARD_COMPATIBLE, EGL_TRUE,
                                     EGL_NONE};
        m.context = eglCreateContext(m.display, context_config(m.display), EGL_NO_CONTEXT, attributes);
        if (m.context == EGL_NO_CONTEXT)
            throw Error("cannot create an OpenGL 3.3 core context with EGL (" + egl_error() + ")");
        make_current();
        // The GL entry points are linked directly (viewer/detail/gl.h); they reach this context
        // only if the GL library dispatches to whichever of GLX or EGL made it current.
        if (!glGetString(GL_VERSION))
            throw Error("the OpenGL library does not dispatch to EGL contexts (a GLVND libGL is needed)");
    } catch (...) {
        if (m.context != EGL_NO_CONTEXT) {
            eglMakeCurrent(m.display, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
            eglDestroyContext(m.display, m.context);
        }
        release_display();
        throw;
    }
}

EglContext::~EglContext() {
    Impl& m = *impl_;
    if (eglGetCurrentContext() == m.context) eglMakeCurrent(m.display, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
    eglDestroyContext(m.display, m.context);
    release_display();
}

void EglContext::make_current() {
    Impl& m = *impl_;
    // Always asked for: a GLX context made current on this thread since (a window) is not
    // seen by eglGetCurrentContext.
    if (!eglMakeCurrent(m.display, EGL_NO_SURFACE, EGL_NO_SURFACE, m.context))
        throw Error("cannot make the EGL context current (" + egl_error() + ")");
}

}  // namespace mofrag::viewer::detail
