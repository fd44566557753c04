#include "solve/rig.h"

#include <algorithm>
#include <cctype>
#include <map>
#include <optional>

#include "core/error.h"
#include "replay/obj.h"

namespace mofrag::solve {

namespace fs = std::filesystem;

namespace {

std::string lower(std::string s) {
    for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    return s;
}

// The ARKit shape a file stem names: directly, or through a side suffix on a shape ARKit has
// once for both sides ("cheekPuff_L" → CheekPuff).
std::optional<int> shape_of(const std::string& stem) {
    if (auto k = arkit_shape_index(stem)) return k;
    if (stem.size() > 2 && stem[stem.size() - 2] == '_') {
        const char s = static_cast<char>(std::tolower(static_cast<unsigned char>(stem.back())));
        if (s == 'l' || s == 'r') return arkit_shape_index(stem.substr(0, stem.size() - 2));
    }
    return std::nullopt;
}

}  // namespace

int Rig::shape_count() const {
    int n = 0;
    for (int k = 0; k < kArkitShapeCount; ++k) n += has(k) ? 1 : 0;
    return n;
}

Rig read_rig(const fs::path& dir, double units_mm) {
    std::error_code ec;
    if (!fs::is_directory(dir, ec)) throw IoError(dir, "no such rig folder");
    std::vector<fs::path> objs;
    for (const auto& e : fs::directory_iterator(dir, ec))
        if (e.is_regular_file() && lower(e.path().extension().string()) == ".obj") objs.push_back(e.path());
    if (ec) throw IoError(dir, "cannot list the rig folder: " + ec.message());
    std::sort(objs.begin(), objs.end());
    std::vector<fs::path> neutral;
    for (const auto& p : objs)
        if (lower(p.stem().string()) == "neutral") neutral = {p};
    if (neutral.empty())
        for (const auto& p : objs)
            if (lower(p.stem().string()).find("neutral") != std::string::npos) neutral.push_back(p);
    if (neutral.empty()) throw FormatError(dir, "no neutral mesh (neutral.obj, or an OBJ with \"neutral\" in its name)");
    if (neutral.size() > 1)
        throw FormatError(dir, "more than one neutral mesh (" + neutral[0].filename().string() + ", " +
                                   neutral[1].filename().string() + "): name one neutral.obj");
    Rig rig;
    rig.dir = dir;
    rig.neutral = replay::read_obj(neutral[0]);
    rig.neutral.V *= units_mm;
    const auto n = rig.neutral.V.rows();
    for (const auto& p : objs) {
        if (p == neutral[0]) continue;
        const std::string stem = p.stem().string();
        const auto k = shape_of(stem);
        if (!k) {
            rig.ignored.push_back(stem);
            continue;
        }
        Mesh m = replay::read_obj(p);
        if (m.V.rows() != n)
            throw FormatError(p, std::to_string(m.V.rows()) + " vertices, the neutral " + neutral[0].filename().string() +
                                     " has " + std::to_string(n));
        auto& d = rig.delta[static_cast<size_t>(*k)];
        if (d.rows() == 0) d = Eigen::MatrixX3d::Zero(n, 3);
        d += m.V * units_mm - rig.neutral.V;
        rig.sources[static_cast<size_t>(*k)].push_back(stem);
    }
    if (rig.shape_count() == 0)
        throw FormatError(dir, "no shape OBJ is named as an ARKit shape (jawOpen.obj, eyeBlink_L.obj, …)");
    return rig;
}

Eigen::MatrixX3d posed_rig(const Rig& rig, const std::array<float, kArkitShapeCount>& weights) {
    Eigen::MatrixX3d V = rig.neutral.V;
    for (int k = 0; k < kArkitShapeCount; ++k)
        if (rig.has(k) && weights[static_cast<size_t>(k)] != 0)
            V += static_cast<double>(weights[static_cast<size_t>(k)]) * rig.delta[static_cast<size_t>(k)];
    return V;
}

}  // namespace mofrag::solve
