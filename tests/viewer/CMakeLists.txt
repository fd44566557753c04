# test_viewer: renderer, off-screen and audio player unit tests (fast; audio on ALSA's "null" PCM).
# test_viewer_headless: off-screen rendering with DISPLAY and WAYLAND_DISPLAY removed (EGL).
# test_viewer_cli: drives the mofrag binary (view / render on generated takes and a loopback
# feed, the ICT FaceKit frame-rate measurement); labelled `slow`.
pkg_check_modules(STB_FOR_TESTS REQUIRED IMPORTED_TARGET imgui)  # stb headers ship with imgui's flags
set(viewer_libs mofrag::viewer mofrag::replay mofrag::capture mofrag::sim PkgConfig::STB_FOR_TESTS)
mofrag_test(test_viewer SOURCES test_render.cpp test_audio.cpp display.cpp LIBS ${viewer_libs})

# One CTest test runs the whole executable under `env -u DISPLAY -u WAYLAND_DISPLAY`; its own
# main() unsets them too, so that running it by hand tests the same.
add_executable(test_viewer_headless test_headless.cpp)
target_link_libraries(test_viewer_headless PRIVATE mofrag::viewer GTest::gtest)
target_compile_options(test_viewer_headless PRIVATE $<$<CONFIG:Release>:-O1>)
add_test(NAME OffscreenRender.HeadlessWithoutADisplay
  COMMAND env -u DISPLAY -u WAYLAND_DISPLAY $<TARGET_FILE:test_viewer_headless>)

add_executable(test_viewer_cli test_view_cli.cpp test_view_fps.cpp display.cpp)
target_link_libraries(test_viewer_cli PRIVATE ${viewer_libs} mofrag_test_support GTest::gtest GTest::gtest_main)
gtest_discover_tests(test_viewer_cli DISCOVERY_TIMEOUT 60
  PROPERTIES LABELS slow TIMEOUT 600
  ENVIRONMENT "MOFRAG_SHARED_DATA=${MOFRAG_SHARED_DATA};MOFRAG_BUILD_DIR=${PROJECT_BINARY_DIR}")
if(TARGET mofrag)
  add_dependencies(test_viewer_cli mofrag)
endif()
