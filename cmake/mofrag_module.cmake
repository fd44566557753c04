# mofrag_module(NAME [PUBLIC deps...] [PRIVATE deps...])
# One static library per folder: every .cpp in the folder is a source, headers are
# included from the repository root ("core/take.h").
function(mofrag_module name)
  cmake_parse_arguments(M "" "" "PUBLIC;PRIVATE" ${ARGN})
  file(GLOB srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
  add_library(mofrag_${name} STATIC ${srcs})
  add_library(mofrag::${name} ALIAS mofrag_${name})
  target_include_directories(mofrag_${name} PUBLIC ${PROJECT_SOURCE_DIR})
  target_link_libraries(mofrag_${name} PUBLIC ${M_PUBLIC} PRIVATE ${M_PRIVATE})
endfunction()

# mofrag_test(NAME SOURCES... LIBS ...): one GoogleTest executable, registered with CTest.
function(mofrag_test name)
  cmake_parse_arguments(T "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE ${T_LIBS} mofrag_test_support GTest::gtest GTest::gtest_main)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60
    PROPERTIES ENVIRONMENT "MOFRAG_SHARED_DATA=${MOFRAG_SHARED_DATA};MOFRAG_BUILD_DIR=${PROJECT_BINARY_DIR}")
endfunction()
