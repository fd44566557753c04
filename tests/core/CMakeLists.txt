# test_core: the core tests. The malloc family is wrapped at link time so the rigid-alignment
# test can count every heap allocation made inside the (statically linked) library, including
# Eigen's, which go to malloc directly rather than through operator new.
file(GLOB srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
mofrag_test(test_core SOURCES ${srcs} LIBS mofrag::core)
target_link_options(test_core PRIVATE
  -Wl,--wrap=malloc -Wl,--wrap=calloc -Wl,--wrap=realloc -Wl,--wrap=aligned_alloc -Wl,--wrap=posix_memalign)
set_target_properties(test_core PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/tests)
