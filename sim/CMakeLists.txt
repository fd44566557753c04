mofrag_module(sim PUBLIC mofrag::core mofrag::replay mofrag::tts PRIVATE nlohmann_json::nlohmann_json Threads::Threads)
