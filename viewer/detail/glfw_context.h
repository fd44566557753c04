#pragma once
#include <string>

struct GLFWwindow;

namespace mofrag::viewer::detail {

/// Initialises GLFW once per process (reference counted); throws mofrag::Error with a
/// one-line reason (no display, no GL driver) if it cannot.
void acquire_glfw();
void release_glfw();
/// Last GLFW error message ("" if none).
std::string last_glfw_error();
/// Creates a window with an OpenGL 3.3 core context (throws mofrag::Error on failure).
GLFWwindow* create_gl_window(int width, int height, const char* title, bool visible);

}  // namespace mofrag::viewer::detail
