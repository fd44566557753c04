mofrag_module(session PUBLIC mofrag::core PRIVATE mofrag::replay mofrag::capture mofrag::live nlohmann_json::nlohmann_json)
