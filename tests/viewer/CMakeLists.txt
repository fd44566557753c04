# test_viewer: renderer, off-screen and audio player unit tests (fast; audio on ALSA's "null" PCM).
# test_viewer_headless: off-screen rendering with DISPLAY and WAYLAND_DISPLAY removed (EGL).
# test_viewer_cli: drives the mofrag binary (view / render on generated takes and a loopback
# feed, the ICT FaceKit frame-rate measurement); labelled `slow`.
pkg_check_modules(STB_FOR_TESTS REQUIRED IMPORTED_TARGET imgui)  # stb headers ship with imgui's flags
# The reference video tests write videos whose frames show their index (coded_video.h).
find_package(OpenCV REQUIRED COMPONENTS core imgproc videoio)
set(viewer_libs mofrag::viewer mofrag::replay mofrag::capture mofrag::sim PkgConfig::STB_FOR_TESTS ${OpenCV_LIBS})
mofrag_test(test_viewer SOURCES test_render.cpp test_audio.cpp test_video_frames.cpp display.cpp LIBS ${viewer_libs})
target_include_directories(test_viewer SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})

# One CTest test runs the whole executable under `env -u DISPLAY -u WAYLAND_DISPLAY`; its own
# main() unsets them too, so that running it by hand tests the same.
add_executable(test_viewer_headless test_headless.cpp)
target_link_libraries(test_viewer_headless PRIVATE mofrag::viewer GTest::gtest)
target_compile_options(test_viewer_headless PRIVATE $<$<CONFIG:Release>:-O1>)
add_test(NAME OffscreenRender.HeadlessWithoutADisplay
  COMMAND env -u DISPLAY -u WAYLAND_DISPLAY $<TARGET_FILE:test_viewer_headless>)

add_executable(test_viewer_cli test_view_cli.cpp test_view_fps.cpp test_reference_video.cpp display.cpp)
target_link_libraries(test_viewer_cli PRIVATE ${viewer_libs} mofrag_test_support GTest::gtest GTest::gtest_main)
target_include_directories(test_viewer_cli SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
gtest_discover_tests(test_viewer_cli DISCOVERY_TIMEOUT 60
  PROPERTIES LABELS slow TIMEOUT 600
  ENVIRONMENT "MOFRAG_SHARED_DATA=${MOFRAG_SHARED_DATA};MOFRAG_BUILD_DIR=${PROJECT_BINARY_DIR}")
if(TARGET mofrag)
  add_dependencies(test_viewer_cli mofrag)
endif()
