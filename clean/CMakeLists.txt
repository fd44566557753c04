mofrag_module(clean PUBLIC mofrag::core)
