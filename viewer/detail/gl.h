#pragma once
// OpenGL 3.3 core entry points. The prototypes are linked directly instead of going through
// a loader library: GLVND's libOpenGL / libGL export every core function, and each call goes
// through libGLdispatch to the vendor library of the context current on the thread, whether
// GLX (the GLFW window) or EGL (the surfaceless off-screen context) made it current.
#ifndef GL_GLEXT_PROTOTYPES
#define GL_GLEXT_PROTOTYPES 1
#endif
#include <GL/gl.h>
#include <GL/glext.h>

#include <string>

namespace mofrag::viewer::gl {

/// Compiles and links a program from GLSL 3.30 sources; throws mofrag::Error with the log.
GLuint program(const char* vertex_source, const char* fragment_source, const std::string& name);

}  // namespace mofrag::viewer::gl
