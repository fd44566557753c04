find_package(CLI11 REQUIRED)
file(GLOB app_srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_executable(mofrag ${app_srcs})
target_include_directories(mofrag PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(mofrag PRIVATE
  mofrag::core mofrag::replay mofrag::tts mofrag::capture mofrag::clean mofrag::deform mofrag::synth mofrag::sim mofrag::bind mofrag::live mofrag::check mofrag::session mofrag::hardware mofrag::align mofrag::stream
  CLI11::CLI11 nlohmann_json::nlohmann_json)
if(TARGET mofrag::viewer)
  target_link_libraries(mofrag PRIVATE mofrag::viewer)
endif()
mofrag_precompile(mofrag <CLI/CLI.hpp> <nlohmann/json.hpp>)
set_target_properties(mofrag PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
