# test_check: the suite file, and a case through the real loopback path (TCP on 127.0.0.1)
# unpaced and in real time.
# test_check_suite: whole suites blessed and checked, deliberate changes, the CLI's exit
# codes, JUnit XML (read back with pugixml) and JSON; labelled `slow` (each test blesses the
# suite in its own process).
# test_check_render: --render-failures to MP4 off-screen (EGL, no display); labelled `slow`.
find_package(pugixml REQUIRED)
mofrag_test(test_check SOURCES test_check.cpp LIBS mofrag::check mofrag::live mofrag::capture)

set(check_test_env "MOFRAG_SHARED_DATA=${MOFRAG_SHARED_DATA};MOFRAG_BUILD_DIR=${PROJECT_BINARY_DIR}")
foreach(t test_check_suite test_check_render)
  add_executable(${t} ${t}.cpp)
  target_link_libraries(${t} PRIVATE mofrag::check mofrag::live mofrag::capture mofrag_test_support
    GTest::gtest GTest::gtest_main)
  target_compile_options(${t} PRIVATE $<$<CONFIG:Release>:-O1>)
  gtest_discover_tests(${t} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS slow TIMEOUT 600 ENVIRONMENT "${check_test_env}")
endforeach()
target_link_libraries(test_check_suite PRIVATE pugixml::pugixml)
if(TARGET mofrag)
  foreach(t test_check_suite test_check_render)
    add_dependencies(${t} mofrag)  # the CLI tests run the binary
  endforeach()
endif()
