# Runs cmake/check_layering.cmake on a copy of bad_tree/ (with the real cmake/layers.txt) and
# passes only if the check fails with exactly the lines of bad_tree.expected (in any order).
#   cmake -DSOURCE_DIR=<repo> -DWORK_DIR=<scratch folder> -P expect_violations.cmake
cmake_minimum_required(VERSION 3.25)
set(here "${SOURCE_DIR}/tests/layering")
file(REMOVE_RECURSE "${WORK_DIR}")
file(MAKE_DIRECTORY "${WORK_DIR}/cmake")
file(COPY "${here}/bad_tree/" DESTINATION "${WORK_DIR}")
file(COPY "${SOURCE_DIR}/cmake/layers.txt" DESTINATION "${WORK_DIR}/cmake")
execute_process(
  COMMAND "${CMAKE_COMMAND}" -DMOFRAG_SOURCE_DIR=${WORK_DIR} -P "${SOURCE_DIR}/cmake/check_layering.cmake"
  RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
message("${out}${err}")
if(rc EQUAL 0)
  message(FATAL_ERROR "expected the layering check to fail on ${WORK_DIR}, it passed")
endif()
string(REGEX MATCHALL "layering: [^\n]*" got "${out}${err}")
file(STRINGS "${here}/bad_tree.expected" want)
list(SORT got)
list(SORT want)
if(NOT got STREQUAL want)
  list(JOIN want "\n  " want_text)
  list(JOIN got "\n  " got_text)
  message(FATAL_ERROR "layering check output differs:\nexpected:\n  ${want_text}\ngot:\n  ${got_text}")
endif()
message(STATUS "layering check failed as expected, with the expected messages")
