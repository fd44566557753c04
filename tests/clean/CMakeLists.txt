file(GLOB srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
mofrag_test(test_clean SOURCES ${srcs} LIBS mofrag::clean mofrag::replay mofrag::sim)
