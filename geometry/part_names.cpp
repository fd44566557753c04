#include "geometry/part_names.h"

#include <cctype>
#include <initializer_list>
#include <string>

namespace mofrag::geometry {

PartClass classify_part(std::string_view name) {
    std::string n(name);
    for (char& c : n) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    auto has = [&n](std::initializer_list<const char*> words) {
        for (const char* w : words)
            if (n.find(w) != std::string::npos) return true;
        return false;
    };
    PartClass p;
    p.eye = has({"eye"});
    p.eyeball = has({"eyeball"});
    p.pupil = has({"pupil"});
    p.iris = has({"iris"});
    p.sclera = has({"sclera"});
    p.cornea = has({"cornea"});
    p.lacrimal = has({"lacrimal"});
    p.occlusion = has({"occlusion"});
    p.tear = has({"tear"});
    p.blend = has({"blend"});
    p.teeth = has({"teeth", "tooth"});
    p.gum = has({"gum"});
    p.tongue = has({"tongue"});
    p.mouth = has({"mouth"});
    p.lash = has({"lash"});
    p.lid = has({"lid"});
    p.brow = has({"brow"});
    p.socket = has({"socket"});
    p.lower = has({"lower", "jaw", "mandib"});
    p.upper = has({"upper", "maxill"});
    return p;
}

}  // namespace mofrag::geometry
