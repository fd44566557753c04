mofrag_module(extra PUBLIC mofrag::core)
