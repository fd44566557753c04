find_package(glfw3 REQUIRED)
# GL: the window's context (GLX, through GLFW). EGL: off-screen contexts without a display
# (Mesa's surfaceless platform). Both dispatch through GLVND, so the GL calls are the same.
find_package(OpenGL REQUIRED COMPONENTS OpenGL EGL)
find_package(glm REQUIRED)
# Debian's libimgui-dev ships libimgui.a with the GLFW and OpenGL 3 backends compiled in
# (headers under imgui/backends), so no backend sources are built here.
pkg_check_modules(IMGUI REQUIRED IMPORTED_TARGET imgui)
# Audio of synthesis outputs goes straight to ALSA's C library (libasound2-dev).
pkg_check_modules(ALSA REQUIRED IMPORTED_TARGET alsa)
# The reference video beside a take is decoded with OpenCV's VideoCapture (FFmpeg backend).
find_package(OpenCV REQUIRED COMPONENTS core imgproc videoio)
mofrag_module(viewer PUBLIC mofrag::core PRIVATE mofrag::geometry glfw OpenGL::GL OpenGL::EGL glm::glm PkgConfig::IMGUI PkgConfig::ALSA
              ${OpenCV_LIBS} ${CMAKE_DL_LIBS})
