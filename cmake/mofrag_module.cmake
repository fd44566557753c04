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
  if("nlohmann_json::nlohmann_json" IN_LIST M_PUBLIC OR "nlohmann_json::nlohmann_json" IN_LIST M_PRIVATE)
    mofrag_precompile(mofrag_${name} <nlohmann/json.hpp>)
  else()
    mofrag_precompile(mofrag_${name})
  endif()
endfunction()

# Precompiled headers: the heavy third-party headers most sources include (parsing them is
# about half of a compile). Off with -DMOFRAG_PCH=OFF.
set(MOFRAG_PCH_HEADERS <Eigen/Core> <Eigen/Dense> <algorithm> <cmath> <filesystem> <functional> <map>
    <memory> <optional> <string> <vector>)
function(mofrag_precompile target)
  if(MOFRAG_PCH)
    target_precompile_headers(${target} PRIVATE ${MOFRAG_PCH_HEADERS} ${ARGN})
  endif()
endfunction()

# mofrag_test(NAME SOURCES... LIBS ... [LABELS L...]): one GoogleTest executable, registered
# with CTest (LABELS on every test of it, e.g. `slow`, which the sanitizer run leaves out).
function(mofrag_test name)
  cmake_parse_arguments(T "" "" "SOURCES;LIBS;LABELS" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE ${T_LIBS} mofrag_test_support GTest::gtest GTest::gtest_main)
  mofrag_precompile(${name} <gtest/gtest.h> <nlohmann/json.hpp> <random> <sstream> <fstream>)
  # Test code itself needs little optimisation (the libraries it drives keep -O3).
  target_compile_options(${name} PRIVATE $<$<CONFIG:Release>:-O1>)
  set(labels)
  if(T_LABELS)
    set(labels LABELS "${T_LABELS}")
  endif()
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60
    PROPERTIES ${labels} ENVIRONMENT "MOFRAG_SHARED_DATA=${MOFRAG_SHARED_DATA};MOFRAG_BUILD_DIR=${PROJECT_BINARY_DIR}")
endfunction()
