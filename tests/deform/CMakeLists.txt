# test_deform: the library tests plus an end-to-end test of `mofrag deform`, which needs the
# file formats of replay to write its inputs.
file(GLOB srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
mofrag_test(test_deform SOURCES ${srcs} LIBS mofrag::deform mofrag::replay nlohmann_json::nlohmann_json)
set_target_properties(test_deform PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/tests)
