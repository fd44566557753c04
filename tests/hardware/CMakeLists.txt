# test_hardware: HID reports and maps; reference video (a clip made by ffmpeg played as the
# camera, recorded beside a take served over TCP, checked against the raw session log).
file(GLOB srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
mofrag_test(test_hardware SOURCES ${srcs} LIBS mofrag::hardware mofrag::capture mofrag::replay)
