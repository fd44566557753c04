# Layering check, CMake script mode:
#   cmake -DMOFRAG_SOURCE_DIR=<tree> [-DMOFRAG_LAYERS=<table>] -P cmake/check_layering.cmake
# Every module has the repository root on its public include path, so an include that goes up
# a floor compiles without complaint; this check is what stops it. It fails when
#   - a .h/.cpp file of a module includes "X/..." for a module X the table does not allow,
#   - a module's CMakeLists.txt names a target mofrag::X (or mofrag_X) the table does not allow,
#   - a folder defines a module (calls mofrag_module) that the table does not list,
#   - the table is not closed (a module may use D but not everything D may use),
#   - a file includes another module's private header, "X/detail/..." (even from a `*` module;
#     tests, bench and fuzz may, since they test those details).
# The table (default <tree>/cmake/layers.txt) has one line per module, `name: deps...`, with
# `*` for modules that may use anything. A module of the table with no folder is skipped.
# Output: one line per violation, then a count; exit status non-zero when there are any.
cmake_minimum_required(VERSION 3.25)

if(NOT DEFINED MOFRAG_SOURCE_DIR)
  message(FATAL_ERROR "layering: pass -DMOFRAG_SOURCE_DIR=<source tree>")
endif()
if(NOT DEFINED MOFRAG_LAYERS)
  set(MOFRAG_LAYERS "${MOFRAG_SOURCE_DIR}/cmake/layers.txt")
endif()
if(NOT EXISTS "${MOFRAG_LAYERS}")
  message(FATAL_ERROR "layering: ${MOFRAG_LAYERS}: no such file (the layering table)")
endif()
file(RELATIVE_PATH table_name "${MOFRAG_SOURCE_DIR}" "${MOFRAG_LAYERS}")

# --- the table -------------------------------------------------------------------------------
set(modules "")
file(STRINGS "${MOFRAG_LAYERS}" table_lines)
set(violations 0)
set(table_line 0)
foreach(l IN LISTS table_lines)
  math(EXPR table_line "${table_line} + 1")
  string(REGEX REPLACE "#.*" "" l "${l}")
  string(STRIP "${l}" l)
  if(l STREQUAL "")
    continue()
  endif()
  if(NOT l MATCHES "^([a-z_0-9]+):(.*)$")
    message(FATAL_ERROR "layering: ${table_name}: `${l}`: expected `module: deps...`")
  endif()
  set(name "${CMAKE_MATCH_1}")
  string(STRIP "${CMAKE_MATCH_2}" deps)
  separate_arguments(deps UNIX_COMMAND "${deps}")
  list(APPEND modules ${name})
  set(allowed_${name} ${deps})
endforeach()

function(allowed_text module out)
  if(allowed_${module} STREQUAL "")
    set(${out} "${module} may use no other module" PARENT_SCOPE)
  else()
    list(JOIN allowed_${module} ", " joined)
    set(${out} "${module} may use only ${joined}" PARENT_SCOPE)
  endif()
endfunction()

macro(violation text)
  message(NOTICE "layering: ${text}")
  math(EXPR violations "${violations} + 1")
endmacro()

# Closure: what a module may use through another module must be in its own line too.
foreach(m IN LISTS modules)
  if("*" IN_LIST allowed_${m})
    continue()
  endif()
  foreach(d IN LISTS allowed_${m})
    if(NOT d IN_LIST modules)
      violation("${table_name}: ${m} may use ${d}, which is not a module of the table")
      continue()
    endif()
    foreach(dd IN LISTS allowed_${d})
      if(dd STREQUAL "*" OR (NOT dd STREQUAL m AND NOT dd IN_LIST allowed_${m}))
        violation("${table_name}: ${m} may use ${d}, which may use ${dd}, so ${m} must list ${dd} too")
      endif()
    endforeach()
  endforeach()
endforeach()

# Line number (1-based) of the first occurrence of `needle` in `text`.
function(line_of text needle out)
  string(FIND "${text}" "${needle}" pos)
  string(SUBSTRING "${text}" 0 ${pos} before)
  string(REGEX MATCHALL "\n" newlines "${before}")
  list(LENGTH newlines n)
  math(EXPR n "${n} + 1")
  set(${out} ${n} PARENT_SCOPE)
endfunction()

# --- every folder that defines a module is in the table ----------------------------------------
file(GLOB top LIST_DIRECTORIES true RELATIVE "${MOFRAG_SOURCE_DIR}" "${MOFRAG_SOURCE_DIR}/*")
foreach(d IN LISTS top)
  if(IS_DIRECTORY "${MOFRAG_SOURCE_DIR}/${d}" AND EXISTS "${MOFRAG_SOURCE_DIR}/${d}/CMakeLists.txt"
     AND NOT d IN_LIST modules)
    file(READ "${MOFRAG_SOURCE_DIR}/${d}/CMakeLists.txt" cml)
    if(cml MATCHES "mofrag_module[ \t]*\\(")
      violation("${d}/CMakeLists.txt defines a module that ${table_name} does not list")
    endif()
  endif()
endforeach()

# --- includes and link dependencies of each checked module ------------------------------------
set(files_checked 0)
set(modules_checked 0)
foreach(m IN LISTS modules)
  if(NOT IS_DIRECTORY "${MOFRAG_SOURCE_DIR}/${m}")
    continue()
  endif()
  # A module that may use anything is still held to the others' detail/ headers; the tests,
  # benchmarks and fuzz targets, which test those details, are not.
  set(uses_anything FALSE)
  if("*" IN_LIST allowed_${m})
    set(uses_anything TRUE)
  endif()
  set(sees_details FALSE)
  if(m STREQUAL "tests" OR m STREQUAL "bench" OR m STREQUAL "fuzz")
    set(sees_details TRUE)
  endif()
  math(EXPR modules_checked "${modules_checked} + 1")
  allowed_text(${m} why)

  file(GLOB_RECURSE srcs RELATIVE "${MOFRAG_SOURCE_DIR}" "${MOFRAG_SOURCE_DIR}/${m}/*.h"
       "${MOFRAG_SOURCE_DIR}/${m}/*.cpp")
  list(SORT srcs)
  foreach(f IN LISTS srcs)
    math(EXPR files_checked "${files_checked} + 1")
    file(READ "${MOFRAG_SOURCE_DIR}/${f}" text)
    set(rest "${text}")
    set(line_base 0)
    while(TRUE)
      # An include directive at the start of a line: `#include "X/..."`.
      string(REGEX MATCH "(^|\n)[ \t]*#[ \t]*include[ \t]*\"([A-Za-z0-9_]+)/[^\"\n]*\"" hit "${rest}")
      if(hit STREQUAL "")
        break()
      endif()
      string(REGEX MATCH "\"([A-Za-z0-9_]+)/[^\"\n]*\"" header "${hit}")
      set(inc_module "${CMAKE_MATCH_1}")
      string(REPLACE "\"" "" header "${header}")
      line_of("${rest}" "${hit}" line)
      if(hit MATCHES "^\n")
        math(EXPR line "${line} + 1")
      endif()
      math(EXPR line "${line_base} + ${line}")
      if(NOT uses_anything AND inc_module IN_LIST modules AND NOT inc_module STREQUAL m
         AND NOT inc_module IN_LIST allowed_${m})
        violation("${f}:${line} includes ${header}, but ${why}")
      elseif(NOT sees_details AND NOT inc_module STREQUAL m AND header MATCHES "^[A-Za-z0-9_]+/detail/")
        violation("${f}:${line} includes ${header}, which is private to ${inc_module} (a detail/ header)")
      endif()
      # Go on after this directive; the line it ends on is counted in `line_base`.
      string(FIND "${rest}" "${hit}" pos)
      string(LENGTH "${hit}" len)
      math(EXPR end "${pos} + ${len}")
      string(SUBSTRING "${rest}" ${end} -1 rest)
      math(EXPR line_base "${line} - 1")
    endwhile()
  endforeach()

  set(cml_path "${MOFRAG_SOURCE_DIR}/${m}/CMakeLists.txt")
  if(EXISTS "${cml_path}" AND NOT uses_anything)
    file(READ "${cml_path}" text)
    string(REGEX REPLACE "#[^\n]*" "" text "${text}")  # comments may name anything
    set(rest "${text}")
    set(line_base 0)
    while(TRUE)
      string(REGEX MATCH "mofrag(::|_)([a-z0-9_]+)" hit "${rest}")
      if(hit STREQUAL "")
        break()
      endif()
      set(dep "${CMAKE_MATCH_2}")
      line_of("${rest}" "${hit}" line)
      math(EXPR line "${line_base} + ${line}")
      if(dep IN_LIST modules AND NOT dep STREQUAL m AND NOT dep IN_LIST allowed_${m})
        violation("${m}/CMakeLists.txt:${line} links ${hit}, but ${why}")
      endif()
      string(FIND "${rest}" "${hit}" pos)
      string(LENGTH "${hit}" len)
      math(EXPR end "${pos} + ${len}")
      string(SUBSTRING "${rest}" ${end} -1 rest)
      math(EXPR line_base "${line} - 1")
    endwhile()
  endif()
endforeach()

if(violations GREATER 0)
  message(FATAL_ERROR "layering: ${violations} violation(s) (allowed dependencies: ${table_name})")
endif()
message(STATUS "layering: ${files_checked} files in ${modules_checked} modules checked, 0 violations")
