mofrag_module(live PUBLIC mofrag::core mofrag::replay mofrag::capture mofrag::clean mofrag::deform mofrag::geometry mofrag::sim mofrag::bind mofrag::solve mofrag::stream nlohmann_json::nlohmann_json)
