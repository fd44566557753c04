#include "viewer/detail/glfw_context.h"

#include "viewer/detail/gl.h"  // before GLFW: GL prototypes
#define GLFW_INCLUDE_NONE
#include <GLFW/glfw3.h>

#include <cstdlib>
#include <mutex>

#include "core/error.h"

namespace mofrag::viewer::detail {

namespace {
std::mutex g_mutex;
int g_users = 0;
std::string g_last_error;

void on_error(int code, const char* text) {
    g_last_error = std::string(text ? text : "unknown error") + " (GLFW error " + std::to_string(code) + ")";
}

std::string display_hint() {
    const char* x = std::getenv("DISPLAY");
    const char* w = std::getenv("WAYLAND_DISPLAY");
    if ((!x || !*x) && (!w || !*w))
        return "no display: DISPLAY is not set (the monitor window needs X11 or Wayland; `xvfb-run -a` gives a virtual one)";
    return "cannot open the display " + std::string(x && *x ? x : w) + ": " + g_last_error;
}
}  // namespace

void acquire_glfw() {
    std::lock_guard lock(g_mutex);
    if (g_users > 0) {
        ++g_users;
        return;
    }
    const char* x = std::getenv("DISPLAY");
    const char* w = std::getenv("WAYLAND_DISPLAY");
    // Without a display GLFW would only fail later with a less helpful message.
    if ((!x || !*x) && (!w || !*w)) throw Error(display_hint());
    glfwSetErrorCallback(on_error);
    if (!glfwInit()) throw Error(display_hint());
    g_users = 1;
}

void release_glfw() {
    std::lock_guard lock(g_mutex);
    if (g_users > 0 && --g_users == 0) glfwTerminate();
}

std::string last_glfw_error() {
    std::lock_guard lock(g_mutex);
    return g_last_error;
}

GLFWwindow* create_gl_window(int width, int height, const char* title, bool visible) {
    glfwDefaultWindowHints();
    glfwWindowHint(GLFW_CONTEXT_VERSION_MAJOR, 3);
    glfwWindowHint(GLFW_CONTEXT_VERSION_MINOR, 3);
    glfwWindowHint(GLFW_OPENGL_PROFILE, GLFW_OPENGL_CORE_PROFILE);
    glfwWindowHint(GLFW_OPENGL_FORWARD_COMPAT, GLFW_TRUE);
    glfwWindowHint(GLFW_VISIBLE, visible ? GLFW_TRUE : GLFW_FALSE);
    // No multisampling on the window: under a software rasteriser (Mesa llvmpipe) 4x MSAA
    // costs about as much as the rest of the frame. Off-screen renders use their own MSAA FBO.
    glfwWindowHint(GLFW_SAMPLES, 0);
    GLFWwindow* win = glfwCreateWindow(width, height, title, nullptr, nullptr);
    if (!win) throw Error("cannot create an OpenGL 3.3 core window: " + last_glfw_error());
    return win;
}

}  // namespace mofrag::viewer::detail
