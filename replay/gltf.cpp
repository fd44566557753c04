#include "replay/gltf.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <map>
#include <nlohmann/json.hpp>

#include "core/error.h"
#include "replay/file_write.h"
#include "replay/obj.h"

namespace mofrag::replay {

namespace fs = std::filesystem;

namespace {

// The shape named by an OBJ stem, and whether it is one side of a shape ARKit has once.
struct ShapeName {
    int index = -1;
    bool one_side = false;
};

ShapeName shape_of(const std::string& stem) {
    if (auto i = arkit_shape_index(stem)) return {*i, false};
    if (stem.size() > 2 && stem[stem.size() - 2] == '_' && std::strchr("LlRr", stem.back()))
        if (auto i = arkit_shape_index(stem.substr(0, stem.size() - 2))) return {*i, true};
    return {};
}

// The binary chunk, built buffer view by buffer view (each 4-byte aligned, as glTF requires
// for float and uint32 components).
struct BinBuilder {
    std::string bytes;
    nlohmann::json views = nlohmann::json::array();
    nlohmann::json accessors = nlohmann::json::array();

    int view(const void* data, std::size_t size, int target) {
        while (bytes.size() % 4) bytes.push_back('\0');
        nlohmann::json v = {{"buffer", 0}, {"byteOffset", bytes.size()}, {"byteLength", size}};
        if (target) v["target"] = target;
        bytes.append(static_cast<const char*>(data), size);
        views.push_back(v);
        return static_cast<int>(views.size()) - 1;
    }
    // Float accessor of `count` elements of `type` ("SCALAR", "VEC3", "VEC4") with min/max.
    int floats(const std::vector<float>& v, int components, const char* type, int target) {
        const std::size_t count = v.size() / static_cast<std::size_t>(components);
        std::vector<float> lo(static_cast<size_t>(components), 0), hi(static_cast<size_t>(components), 0);
        for (std::size_t i = 0; i < count; ++i)
            for (int c = 0; c < components; ++c) {
                const float x = v[i * static_cast<size_t>(components) + static_cast<size_t>(c)];
                if (i == 0 || x < lo[static_cast<size_t>(c)]) lo[static_cast<size_t>(c)] = x;
                if (i == 0 || x > hi[static_cast<size_t>(c)]) hi[static_cast<size_t>(c)] = x;
            }
        const int bv = view(v.data(), v.size() * sizeof(float), target);
        accessors.push_back({{"bufferView", bv}, {"componentType", 5126}, {"count", count}, {"type", type}, {"min", lo}, {"max", hi}});
        return static_cast<int>(accessors.size()) - 1;
    }
};

std::vector<float> as_floats(const Eigen::MatrixX3d& M, double scale = 1) {
    std::vector<float> out(static_cast<size_t>(M.rows()) * 3);
    for (Eigen::Index i = 0; i < M.rows(); ++i)
        for (int c = 0; c < 3; ++c) out[static_cast<size_t>(i) * 3 + static_cast<size_t>(c)] = static_cast<float>(M(i, c) * scale);
    return out;
}

void put_u32(std::string& s, std::uint32_t v) {
    char b[4];
    std::memcpy(b, &v, 4);  // GLB numbers are little-endian, as is every machine mofrag runs on
    s.append(b, 4);
}

}  // namespace

ArkitRig read_arkit_rig(const fs::path& dir, const fs::path& neutral) {
    std::error_code ec;
    if (!fs::is_directory(dir, ec)) throw IoError(dir, "not a folder (a rig folder holds a neutral OBJ and ARKit-named shape OBJs)");
    ArkitRig rig;
    std::vector<fs::path> objs;
    for (const auto& e : fs::directory_iterator(dir))
        if (e.is_regular_file() && e.path().extension() == ".obj") objs.push_back(e.path());
    std::sort(objs.begin(), objs.end());
    if (!neutral.empty()) {
        rig.neutral_path = neutral.is_absolute() || fs::exists(neutral) ? neutral : dir / neutral;
    } else {
        for (const auto& p : objs) {
            std::string stem = p.stem().string();
            std::transform(stem.begin(), stem.end(), stem.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
            if (stem.find("neutral") != std::string::npos) {
                if (!rig.neutral_path.empty()) throw IoError(dir, "two neutral OBJs (" + rig.neutral_path.filename().string() + ", " + p.filename().string() + "); name one");
                rig.neutral_path = p;
            }
        }
        if (rig.neutral_path.empty()) throw IoError(dir, "no neutral OBJ (a file named *neutral*.obj)");
    }
    rig.neutral = read_obj(rig.neutral_path);
    const Eigen::Index n = rig.neutral.V.rows();
    std::map<int, std::pair<Eigen::MatrixX3d, std::vector<std::string>>> sides, whole;
    for (const auto& p : objs) {
        if (fs::equivalent(p, rig.neutral_path, ec)) continue;
        const ShapeName s = shape_of(p.stem().string());
        if (s.index < 0) continue;
        const Mesh m = read_obj(p);
        if (m.V.rows() != n)
            throw FormatError(p, "has " + std::to_string(m.V.rows()) + " vertices, the neutral " + rig.neutral_path.filename().string() +
                                     " has " + std::to_string(n));
        auto& slot = (s.one_side ? sides : whole)[s.index];
        if (slot.first.rows() == 0) slot.first = Eigen::MatrixX3d::Zero(n, 3);
        slot.first += m.V - rig.neutral.V;
        slot.second.push_back(p.filename().string());
    }
    for (auto& [i, s] : sides)
        if (!whole.count(i)) whole[i] = std::move(s);
    for (auto& [i, s] : whole) {
        rig.shapes.push_back(i);
        rig.deltas.push_back(std::move(s.first));
        std::string src;
        for (const auto& f : s.second) src += (src.empty() ? "" : " + ") + f;
        rig.sources.push_back(src);
    }
    return rig;
}

Eigen::Quaterniond head_rotation(const Eigen::Vector3d& ypr) {
    return (Eigen::AngleAxisd(ypr[0], Eigen::Vector3d::UnitY()) * Eigen::AngleAxisd(ypr[1], Eigen::Vector3d::UnitX()) *
            Eigen::AngleAxisd(ypr[2], Eigen::Vector3d::UnitZ()))
        .normalized();
}

bool GltfExportOptions::valid(std::string* why) const {
    if (!(mm_per_unit > 0) || !std::isfinite(mm_per_unit)) {
        if (why) *why = "the mesh's units must be a positive number of mm";
        return false;
    }
    return true;
}

void write_glb_animation(const fs::path& path, const ArkitRig& rig, const std::vector<FaceWeights>& frames,
                         const GltfExportOptions& options) {
    std::string why;
    if (!options.valid(&why)) throw UsageError(why);
    if (frames.empty()) throw UsageError("no frames of weights to animate");
    const Mesh& m = rig.neutral;
    BinBuilder bin;
    nlohmann::json attributes = {{"POSITION", bin.floats(as_floats(m.V), 3, "VEC3", 34962)}};
    if (m.UV.rows() == m.V.rows() && m.UV.rows() > 0) {
        std::vector<float> uv(static_cast<size_t>(m.UV.rows()) * 2);
        for (Eigen::Index i = 0; i < m.UV.rows(); ++i) {
            uv[static_cast<size_t>(i) * 2] = static_cast<float>(m.UV(i, 0));
            uv[static_cast<size_t>(i) * 2 + 1] = static_cast<float>(1.0 - m.UV(i, 1));  // glTF's v runs down the image
        }
        const int bv = bin.view(uv.data(), uv.size() * sizeof(float), 34962);
        bin.accessors.push_back({{"bufferView", bv}, {"componentType", 5126}, {"count", m.UV.rows()}, {"type", "VEC2"}});
        attributes["TEXCOORD_0"] = static_cast<int>(bin.accessors.size()) - 1;
    }
    std::vector<std::uint32_t> indices(static_cast<size_t>(m.F.rows()) * 3);
    for (Eigen::Index f = 0; f < m.F.rows(); ++f)
        for (int c = 0; c < 3; ++c) indices[static_cast<size_t>(f) * 3 + static_cast<size_t>(c)] = static_cast<std::uint32_t>(m.F(f, c));
    const int ibv = bin.view(indices.data(), indices.size() * 4, 34963);
    bin.accessors.push_back({{"bufferView", ibv}, {"componentType", 5125}, {"count", indices.size()}, {"type", "SCALAR"},
                             {"min", {0}}, {"max", {m.V.rows() > 0 ? m.V.rows() - 1 : 0}}});
    const int index_accessor = static_cast<int>(bin.accessors.size()) - 1;
    nlohmann::json targets = nlohmann::json::array(), names = nlohmann::json::array();
    for (std::size_t t = 0; t < rig.shapes.size(); ++t) {
        targets.push_back({{"POSITION", bin.floats(as_floats(rig.deltas[t]), 3, "VEC3", 34962)}});
        names.push_back(std::string(kArkitShapeNames[static_cast<size_t>(rig.shapes[t])]));
    }
    nlohmann::json primitive = {{"attributes", attributes}, {"indices", index_accessor}, {"mode", 4}};
    nlohmann::json mesh = {{"name", options.mesh_name}, {"primitives", {primitive}}};
    if (!rig.shapes.empty()) {
        mesh["primitives"][0]["targets"] = targets;
        mesh["weights"] = std::vector<double>(rig.shapes.size(), 0.0);
        mesh["extras"] = {{"targetNames", names}};
    }

    // The animation: one time line for weights, rotation and translation.
    std::vector<float> times, weights, rotations, translations;
    for (const FaceWeights& w : frames) {
        times.push_back(static_cast<float>(w.time_s - frames.front().time_s));
        for (int s : rig.shapes) weights.push_back(std::clamp(w.shapes[static_cast<size_t>(s)], 0.0f, 1.0f));
        const Eigen::Quaterniond q = head_rotation(w.head_ypr_rad);
        for (double c : {q.x(), q.y(), q.z(), q.w()}) rotations.push_back(static_cast<float>(c));
        for (int c = 0; c < 3; ++c) translations.push_back(static_cast<float>(w.head_translation_mm[c] / options.mm_per_unit));
    }
    for (std::size_t i = 1; i < times.size(); ++i)
        if (!(times[i] > times[i - 1])) throw UsageError("frame times must increase (frame " + std::to_string(i) + ")");
    const int input = bin.floats(times, 1, "SCALAR", 0);
    nlohmann::json samplers = nlohmann::json::array(), channels = nlohmann::json::array();
    auto channel = [&](int output, const char* target_path) {
        samplers.push_back({{"input", input}, {"output", output}, {"interpolation", "LINEAR"}});
        channels.push_back({{"sampler", samplers.size() - 1}, {"target", {{"node", 0}, {"path", target_path}}}});
    };
    if (!rig.shapes.empty()) channel(bin.floats(weights, 1, "SCALAR", 0), "weights");
    channel(bin.floats(rotations, 4, "VEC4", 0), "rotation");
    channel(bin.floats(translations, 3, "VEC3", 0), "translation");
    while (bin.bytes.size() % 4) bin.bytes.push_back('\0');

    nlohmann::json gltf = {
        {"asset", {{"version", "2.0"}, {"generator", "mofrag 0.1.0"}}},
        {"scene", 0},
        {"scenes", {{{"nodes", {0}}}}},
        {"nodes", {{{"name", options.mesh_name}, {"mesh", 0}}}},
        {"meshes", {mesh}},
        {"accessors", bin.accessors},
        {"bufferViews", bin.views},
        {"buffers", {{{"byteLength", bin.bytes.size()}}}},
        {"animations", {{{"name", options.animation_name}, {"samplers", samplers}, {"channels", channels}}}},
    };
    std::string json = gltf.dump();
    while (json.size() % 4) json.push_back(' ');  // the JSON chunk is padded with spaces

    std::string glb;
    glb.reserve(12 + 8 + json.size() + 8 + bin.bytes.size());
    put_u32(glb, 0x46546C67);  // "glTF"
    put_u32(glb, 2);
    put_u32(glb, static_cast<std::uint32_t>(12 + 8 + json.size() + 8 + bin.bytes.size()));
    put_u32(glb, static_cast<std::uint32_t>(json.size()));
    put_u32(glb, 0x4E4F534A);  // "JSON"
    glb += json;
    put_u32(glb, static_cast<std::uint32_t>(bin.bytes.size()));
    put_u32(glb, 0x004E4942);  // "BIN\0"
    glb += bin.bytes;
    replace_file_bytes(path, glb);
}

}  // namespace mofrag::replay
