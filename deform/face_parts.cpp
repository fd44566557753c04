#include "deform/face_parts.h"

#include <algorithm>
#include <array>
#include <limits>
#include <map>
#include <string_view>

#include "geometry/components.h"
#include "geometry/part_names.h"

namespace mofrag::deform {

namespace {

struct Piece {
    std::string label;  // group name or "component N"
    std::vector<int> vertices;
    RigidPart::Follows follows = RigidPart::Follows::head;
    bool mouth = false;  // teeth, gums, tongue
    bool teeth = false;
    bool decided = false;  // its name says upper / lower
    double height = 0;     // mean y, mm
};

}  // namespace

std::string_view follows_name(RigidPart::Follows f) {
    return f == RigidPart::Follows::jaw ? "jaw" : f == RigidPart::Follows::skin ? "skin" : "head";
}

std::optional<RigidPart::Follows> follows_from_name(std::string_view name) {
    if (name == "head") return RigidPart::Follows::head;
    if (name == "jaw") return RigidPart::Follows::jaw;
    if (name == "skin") return RigidPart::Follows::skin;
    return std::nullopt;
}

std::vector<RigidPart> find_rigid_parts(const Mesh& mesh, const Positions& skin_rest) {
    const int nv = mesh.vertex_count();
    const auto nf = mesh.F.rows();
    if (nv == 0 || nf == 0) return {};
    const bool groups = !mesh.group_names.empty() && mesh.face_group.size() == nf;
    auto group_of_face = [&](Eigen::Index f) {
        const int g = groups ? mesh.face_group[f] : -1;
        return g >= 0 && g < static_cast<int>(mesh.group_names.size()) ? g : -1;
    };
    std::vector<char> named_rigid_group(groups ? mesh.group_names.size() : 0, 0);
    for (size_t g = 0; g < named_rigid_group.size(); ++g) named_rigid_group[g] = geometry::classify_part(mesh.group_names[g]).non_skin();

    // Components (shared vertices) and, per vertex, its first face's group and whether every
    // face around it is in a non-skin-named group.
    std::vector<int> vertex_group(static_cast<size_t>(nv), -2);  // -2: used by no face
    std::vector<char> vertex_named_rigid(static_cast<size_t>(nv), 1);
    for (Eigen::Index f = 0; f < nf; ++f) {
        const int g = group_of_face(f);
        const bool rigid_name = g >= 0 && named_rigid_group[static_cast<size_t>(g)];
        for (int c = 0; c < 3; ++c) {
            const int v = mesh.F(f, c);
            if (v < 0 || v >= nv) return {};  // not a usable mesh: nothing to say about parts
            if (vertex_group[static_cast<size_t>(v)] == -2) vertex_group[static_cast<size_t>(v)] = g;
            if (!rigid_name) vertex_named_rigid[static_cast<size_t>(v)] = 0;
        }
    }
    int components = 0;
    const std::vector<int> component = geometry::vertex_components(nv, mesh.F, &components);

    // Where the markers lie: the nearest vertex of each, preferring vertices that are not in a
    // non-skin-named group (an eyelid marker may be nearer to the eyeball than to the lid).
    std::vector<char> skin_component(static_cast<size_t>(components), 0);
    std::vector<char> touched_group(groups ? mesh.group_names.size() : 0, 0);
    std::vector<char> is_marker_vertex(static_cast<size_t>(nv), 0);
    for (Eigen::Index m = 0; m < skin_rest.rows(); ++m) {
        if (!skin_rest.row(m).allFinite()) continue;
        int best[2] = {-1, -1};  // [0]: any vertex, [1]: not non-skin-named
        double best_d[2] = {std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity()};
        for (int v = 0; v < nv; ++v) {
            if (component[static_cast<size_t>(v)] < 0) continue;
            const double d = (mesh.V.row(v) - skin_rest.row(m)).squaredNorm();
            if (d < best_d[0]) best_d[0] = d, best[0] = v;
            if (!vertex_named_rigid[static_cast<size_t>(v)] && d < best_d[1]) best_d[1] = d, best[1] = v;
        }
        const int v = best[1] >= 0 ? best[1] : best[0];
        if (v < 0) continue;
        skin_component[static_cast<size_t>(component[static_cast<size_t>(v)])] = 1;
        is_marker_vertex[static_cast<size_t>(v)] = 1;
    }
    if (groups)
        for (Eigen::Index f = 0; f < nf; ++f)
            for (int c = 0; c < 3; ++c)
                if (is_marker_vertex[static_cast<size_t>(mesh.F(f, c))] && group_of_face(f) >= 0)
                    touched_group[static_cast<size_t>(group_of_face(f))] = 1;

    // Rigid vertices: those of components no marker lies on, and, on a skin component, those
    // whose faces all belong to untouched non-skin-named groups. Pieces: (component, group).
    std::map<std::pair<int, int>, size_t> piece_of;
    std::vector<Piece> pieces;
    for (int v = 0; v < nv; ++v) {
        const int c = component[static_cast<size_t>(v)];
        if (c < 0) continue;
        const int g = vertex_group[static_cast<size_t>(v)];
        bool rigid = !skin_component[static_cast<size_t>(c)];
        if (!rigid && vertex_named_rigid[static_cast<size_t>(v)] && groups) {
            rigid = true;  // every face of v is in a non-skin-named group; none of them touched?
        }
        if (!rigid) continue;
        if (skin_component[static_cast<size_t>(c)] && g >= 0 && touched_group[static_cast<size_t>(g)]) continue;
        auto [it, added] = piece_of.try_emplace({c, g}, pieces.size());
        if (added) {
            Piece p;
            p.label = g >= 0 ? mesh.group_names[static_cast<size_t>(g)] : "component " + std::to_string(c);
            pieces.push_back(std::move(p));
        }
        pieces[it->second].vertices.push_back(v);
    }
    if (pieces.empty()) return {};

    // Upper or lower mouth. Mesh space is +Y up (the procedural rig, the ICT FaceKit).
    for (Piece& p : pieces) {
        const geometry::PartClass name = geometry::classify_part(p.label);
        double sum = 0;
        for (int v : p.vertices) sum += mesh.V(v, 1);
        p.height = sum / static_cast<double>(p.vertices.size());
        p.teeth = name.teeth;
        p.mouth = name.oral();
        if (name.lash) {
            // A lash grows from its lid and moves with it, not with the head.
            p.follows = RigidPart::Follows::skin;
            p.decided = true;
        } else if (name.lower) {
            p.follows = RigidPart::Follows::jaw;
            p.decided = true;
        } else if (name.upper) {
            p.decided = true;
        } else if (name.tongue && !name.gum && !name.teeth) {
            p.follows = RigidPart::Follows::jaw;
            p.decided = true;
        }
    }
    // The split height: the widest gap between the heights of the teeth pieces (the mouth
    // pieces when fewer than two are teeth).
    std::vector<double> heights;
    for (const Piece& p : pieces)
        if (p.teeth && !p.decided) heights.push_back(p.height);
    if (heights.size() < 2) {
        heights.clear();
        for (const Piece& p : pieces)
            if (p.mouth && !p.decided) heights.push_back(p.height);
    }
    std::vector<Piece> out;
    std::sort(heights.begin(), heights.end());
    double split = std::numeric_limits<double>::quiet_NaN(), gap = 0;
    for (size_t k = 1; k < heights.size(); ++k)
        if (heights[k] - heights[k - 1] > gap) gap = heights[k] - heights[k - 1], split = 0.5 * (heights[k] + heights[k - 1]);
    for (Piece& p : pieces) {
        if (!p.mouth || p.decided || !(gap > 0)) {
            out.push_back(std::move(p));
            continue;
        }
        Piece above = p, below = p;
        above.vertices.clear();
        below.vertices.clear();
        for (int v : p.vertices) (mesh.V(v, 1) >= split ? above : below).vertices.push_back(v);
        below.follows = RigidPart::Follows::jaw;
        const double n = static_cast<double>(p.vertices.size());
        // A tooth moves as one (its crown may reach past the split), so does a piece mostly on
        // one side; one with a good share on both sides (gums and tongue in one surface) is
        // cut at the split.
        if (!p.teeth && static_cast<double>(above.vertices.size()) >= 0.25 * n &&
            static_cast<double>(below.vertices.size()) >= 0.25 * n) {
            out.push_back(std::move(above));
            out.push_back(std::move(below));
        } else {
            p.follows = p.height < split ? RigidPart::Follows::jaw : RigidPart::Follows::head;
            out.push_back(std::move(p));
        }
    }

    // One part per (label, follows); a label with parts of both kinds says "upper" / "lower".
    std::map<std::string, std::array<bool, 2>> kinds;
    for (const Piece& p : out) kinds[p.label][p.follows == RigidPart::Follows::jaw] = true;
    std::vector<RigidPart> parts;
    std::map<std::pair<std::string, int>, size_t> part_of;
    for (Piece& p : out) {
        if (p.vertices.empty()) continue;
        const bool jaw = p.follows == RigidPart::Follows::jaw;
        const auto& k = kinds[p.label];
        const std::string name = k[0] && k[1] && !p.decided ? p.label + (jaw ? " lower" : " upper") : p.label;
        auto [it, added] = part_of.try_emplace({name, jaw}, parts.size());
        if (added) parts.push_back(RigidPart{name, {}, p.follows});
        auto& vs = parts[it->second].vertices;
        vs.insert(vs.end(), p.vertices.begin(), p.vertices.end());
    }
    for (RigidPart& part : parts) {
        std::sort(part.vertices.begin(), part.vertices.end());
        part.vertices.erase(std::unique(part.vertices.begin(), part.vertices.end()), part.vertices.end());
    }
    return parts;
}

}  // namespace mofrag::deform
