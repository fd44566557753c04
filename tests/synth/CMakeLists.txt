# test_synth: selection, warping, blending, the unit database and `mofrag synth` / `corpus` end
# to end. test_synth_coverage: `corpus coverage` and `simulate --set general` against running
# text the sets were not chosen from (labelled `slow`: Festival's front end over the 720
# sentences of the general set takes minutes under the sanitizers).
file(GLOB srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
list(REMOVE_ITEM srcs ${CMAKE_CURRENT_SOURCE_DIR}/test_coverage.cpp)
mofrag_test(test_synth SOURCES ${srcs} LIBS mofrag::synth)
mofrag_test(test_synth_coverage SOURCES test_coverage.cpp LIBS mofrag::synth mofrag::replay nlohmann_json::nlohmann_json LABELS slow)
