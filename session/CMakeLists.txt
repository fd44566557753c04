mofrag_module(session PUBLIC mofrag::core mofrag::align mofrag::live
              PRIVATE mofrag::replay mofrag::capture mofrag::synth mofrag::hardware nlohmann_json::nlohmann_json)
