# mofrag::capture in a comment is not a dependency
mofrag_module(deform PUBLIC mofrag::core
  PRIVATE mofrag::capture)
