# test_stream: Live Link Face packets and OSC over real UDP on 127.0.0.1 (read by a decoder
# written in the test and by liblo's oscdump), and `mofrag stream` end to end.
file(GLOB srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
mofrag_test(test_stream SOURCES ${srcs} LIBS mofrag::stream mofrag::replay)
