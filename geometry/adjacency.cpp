#include "geometry/adjacency.h"

#include <algorithm>

namespace mofrag::geometry {

namespace {

bool face_ok(const Eigen::MatrixX3i& F, Eigen::Index t, int vertex_count) {
    for (int k = 0; k < 3; ++k)
        if (F(t, k) < 0 || F(t, k) >= vertex_count) return false;
    return true;
}

}  // namespace

VertexLists vertex_adjacency(int vertex_count, const Eigen::MatrixX3i& F) {
    const size_t nv = static_cast<size_t>(std::max(vertex_count, 0));
    std::vector<std::vector<int>> nb(nv);
    for (Eigen::Index t = 0; t < F.rows(); ++t) {
        if (!face_ok(F, t, vertex_count)) continue;
        for (int k = 0; k < 3; ++k)
            for (int j = 1; j < 3; ++j) nb[static_cast<size_t>(F(t, k))].push_back(F(t, (k + j) % 3));
    }
    VertexLists out;
    out.start.assign(nv + 1, 0);
    for (size_t v = 0; v < nv; ++v) {
        auto& n = nb[v];
        std::sort(n.begin(), n.end());
        n.erase(std::unique(n.begin(), n.end()), n.end());
        out.start[v + 1] = out.start[v] + static_cast<int>(n.size());
    }
    out.items.reserve(static_cast<size_t>(out.start.back()));
    for (const auto& n : nb) out.items.insert(out.items.end(), n.begin(), n.end());
    return out;
}

VertexLists vertex_faces(int vertex_count, const Eigen::MatrixX3i& F) {
    const size_t nv = static_cast<size_t>(std::max(vertex_count, 0));
    VertexLists out;
    out.start.assign(nv + 1, 0);
    for (Eigen::Index t = 0; t < F.rows(); ++t)
        if (face_ok(F, t, vertex_count))
            for (int k = 0; k < 3; ++k) ++out.start[static_cast<size_t>(F(t, k)) + 1];
    for (size_t v = 0; v < nv; ++v) out.start[v + 1] += out.start[v];
    out.items.assign(static_cast<size_t>(out.start.back()), 0);
    std::vector<int> fill(out.start.begin(), out.start.end() - 1);
    for (Eigen::Index t = 0; t < F.rows(); ++t)
        if (face_ok(F, t, vertex_count))
            for (int k = 0; k < 3; ++k)
                out.items[static_cast<size_t>(fill[static_cast<size_t>(F(t, k))]++)] = static_cast<int>(t);
    return out;
}

}  // namespace mofrag::geometry
