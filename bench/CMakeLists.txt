find_package(benchmark REQUIRED)
# One benchmark executable per source: bench/NAME.cpp -> bench_NAME. Each links every module
# it may need; the linker drops the rest.
file(GLOB bench_srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
foreach(src ${bench_srcs})
  get_filename_component(name ${src} NAME_WE)
  add_executable(bench_${name} ${src})
  target_include_directories(bench_${name} PRIVATE ${PROJECT_SOURCE_DIR})
  target_link_libraries(bench_${name} PRIVATE mofrag::core mofrag::replay mofrag::capture mofrag::clean
    mofrag::deform mofrag::synth mofrag::sim benchmark::benchmark
    mofrag::live mofrag::check mofrag::align mofrag::stream nlohmann_json::nlohmann_json)
  target_compile_definitions(bench_${name} PRIVATE MOFRAG_DEFAULT_SHARED_DATA="${MOFRAG_SHARED_DATA}")
endforeach()
