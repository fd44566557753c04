find_package(GTest REQUIRED)
include(GoogleTest)

add_library(mofrag_test_support STATIC support/test_support.cpp)
target_include_directories(mofrag_test_support PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(mofrag_test_support PUBLIC mofrag::core GTest::gtest)
target_compile_definitions(mofrag_test_support PRIVATE
  MOFRAG_DEFAULT_SHARED_DATA="${MOFRAG_SHARED_DATA}" MOFRAG_DEFAULT_BUILD_DIR="${PROJECT_BINARY_DIR}"
  MOFRAG_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# One test executable per module folder: tests/NAME/*.cpp -> test_NAME linked to mofrag::NAME.
# A folder with its own CMakeLists.txt says more (extra libraries, several executables).
file(GLOB test_dirs LIST_DIRECTORIES true RELATIVE ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/*)
foreach(d ${test_dirs})
  if(NOT IS_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/${d} OR d STREQUAL "support")
    continue()
  endif()
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${d}/CMakeLists.txt)
    add_subdirectory(${d})
  else()
    file(GLOB srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${d}/*.cpp)
    if(srcs)
      mofrag_test(test_${d} SOURCES ${srcs} LIBS mofrag::${d})
    endif()
  endif()
endforeach()
