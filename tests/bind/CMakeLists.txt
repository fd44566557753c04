# test_bind: binding a studio take to the ICT FaceKit mesh with ground truth, the binding
# file, the real facial take, and `mofrag bind` / `--binding` end to end.
file(GLOB srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
mofrag_test(test_bind SOURCES ${srcs} LIBS mofrag::bind mofrag::live mofrag::capture mofrag::replay nlohmann_json::nlohmann_json)
