# The layering table (cmake/layers.txt) holds for the tree, and the check really fails on a
# tree that breaks it, with the expected messages.
add_test(NAME Layering.Tree
  COMMAND ${CMAKE_COMMAND} -DMOFRAG_SOURCE_DIR=${PROJECT_SOURCE_DIR} -P ${PROJECT_SOURCE_DIR}/cmake/check_layering.cmake)
add_test(NAME Layering.CheckFailsOnBadTree
  COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR} -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/bad_tree
          -P ${CMAKE_CURRENT_SOURCE_DIR}/expect_violations.cmake)
