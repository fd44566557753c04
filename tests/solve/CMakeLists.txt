# test_solve: the bounded least squares, rig folders, the solver on a small rig with known
# weights, and `mofrag solve` end to end (no shared data; fast).
# test_solve_accuracy: takes generated from known weight curves on the ICT FaceKit through
# random marker layouts, bound by `bind`; weight RMSE and mesh error against BIDs. Labelled
# `slow` (shared data, binding several takes), so the sanitizer run leaves it out.
mofrag_test(test_solve SOURCES test_solve.cpp ../viewer/display.cpp
  LIBS mofrag::solve mofrag::live mofrag::bind mofrag::replay nlohmann_json::nlohmann_json)
mofrag_test(test_solve_accuracy SOURCES test_solve_accuracy.cpp
  LIBS mofrag::solve mofrag::live mofrag::bind mofrag::replay nlohmann_json::nlohmann_json
  LABELS slow)
