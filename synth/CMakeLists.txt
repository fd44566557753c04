mofrag_module(synth PUBLIC mofrag::core mofrag::replay mofrag::tts PRIVATE mofrag::clean nlohmann_json::nlohmann_json)
