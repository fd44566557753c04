mofrag_module(synth PUBLIC mofrag::core mofrag::replay mofrag::tts PRIVATE nlohmann_json::nlohmann_json)
