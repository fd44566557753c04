mofrag_module(solve PUBLIC mofrag::core mofrag::deform mofrag::replay PRIVATE nlohmann_json::nlohmann_json)
