# test_check: suites through the real loopback path (TCP on 127.0.0.1), compared with goldens.
# test_check_render: --render-failures to MP4 off-screen (EGL, no display); labelled `slow`.
find_package(pugixml REQUIRED)
mofrag_test(test_check SOURCES test_check.cpp LIBS mofrag::check mofrag::live mofrag::capture pugixml::pugixml)
add_executable(test_check_render test_check_render.cpp)
target_link_libraries(test_check_render PRIVATE mofrag::live mofrag_test_support GTest::gtest GTest::gtest_main)
target_compile_options(test_check_render PRIVATE $<$<CONFIG:Release>:-O1>)
gtest_discover_tests(test_check_render DISCOVERY_TIMEOUT 60
  PROPERTIES LABELS slow TIMEOUT 600
  ENVIRONMENT "MOFRAG_SHARED_DATA=${MOFRAG_SHARED_DATA};MOFRAG_BUILD_DIR=${PROJECT_BINARY_DIR}")
if(TARGET mofrag)
  add_dependencies(test_check mofrag)  # the CLI tests run the binary
  add_dependencies(test_check_render mofrag)
endif()
