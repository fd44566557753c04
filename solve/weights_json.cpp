#include "solve/weights_json.h"

#include <nlohmann/json.hpp>
#include <string>

#include "replay/file_write.h"

namespace mofrag::solve {

void write_weights_json(const std::filesystem::path& path, const std::vector<FaceWeights>& frames, double rate_hz) {
    nlohmann::json j;
    j["format"] = "mofrag-arkit-weights";
    j["version"] = 1;
    j["rate_hz"] = rate_hz;
    nlohmann::json names = nlohmann::json::array();
    for (auto n : kArkitShapeNames) names.push_back(std::string(n));
    j["shapes"] = std::move(names);
    nlohmann::json fr = nlohmann::json::array();
    for (const FaceWeights& w : frames) {
        nlohmann::json weights = nlohmann::json::array();
        for (float v : w.shapes) weights.push_back(v);
        fr.push_back({{"frame", w.frame},
                      {"time_s", w.time_s},
                      {"valid", w.valid},
                      {"weights", std::move(weights)},
                      {"head_ypr_rad", {w.head_ypr_rad.x(), w.head_ypr_rad.y(), w.head_ypr_rad.z()}},
                      {"head_translation_mm",
                       {w.head_translation_mm.x(), w.head_translation_mm.y(), w.head_translation_mm.z()}}});
    }
    j["frames"] = std::move(fr);
    replay::replace_file_bytes(path, j.dump() + "\n");
}

}  // namespace mofrag::solve
