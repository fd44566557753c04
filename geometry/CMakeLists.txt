mofrag_module(geometry PUBLIC mofrag::core)
