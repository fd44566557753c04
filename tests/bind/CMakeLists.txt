# test_bind: binding a studio take to the ICT FaceKit mesh with ground truth, the binding
# file, the real facial take, and `mofrag bind` / `--binding` end to end. Labelled `slow`: each
# test process binds a take (about 2 minutes under ASan/UBSan), so the sanitizer run of CI
# leaves them out; they run in the release suite.
file(GLOB srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
mofrag_test(test_bind SOURCES ${srcs} LIBS mofrag::bind mofrag::live mofrag::capture mofrag::replay nlohmann_json::nlohmann_json
  LABELS slow)
