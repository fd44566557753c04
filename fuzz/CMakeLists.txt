# libFuzzer targets: fuzz/NAME.cpp -> fuzz_NAME (clang, -fsanitize=fuzzer). Built by the
# `fuzz` preset only; scripts/quickstart runs each for a fixed time.
file(GLOB fuzz_srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
foreach(src ${fuzz_srcs})
  get_filename_component(name ${src} NAME_WE)
  add_executable(fuzz_${name} ${src})
  target_include_directories(fuzz_${name} PRIVATE ${PROJECT_SOURCE_DIR})
  target_link_libraries(fuzz_${name} PRIVATE mofrag::core mofrag::replay mofrag::capture)
  target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer,address,undefined)
endforeach()
