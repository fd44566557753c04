mofrag_module(check PUBLIC mofrag::live mofrag::core mofrag::replay mofrag::capture mofrag::clean mofrag::deform mofrag::sim nlohmann_json::nlohmann_json)
