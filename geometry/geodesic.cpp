#include "geometry/geodesic.h"

#include <functional>
#include <limits>
#include <queue>
#include <utility>

#include "geometry/adjacency.h"

namespace mofrag::geometry {

std::vector<double> geodesic_distances(const Eigen::MatrixX3d& V, const Eigen::MatrixX3i& F,
                                       const std::vector<int>& sources, const std::vector<char>& allowed) {
    const int nv = static_cast<int>(V.rows());
    auto ok = [&](int v) { return v >= 0 && v < nv && (allowed.empty() || allowed[static_cast<size_t>(v)]); };
    const VertexLists next = vertex_adjacency(nv, F);
    std::vector<double> way(static_cast<size_t>(nv), std::numeric_limits<double>::infinity());
    using Item = std::pair<double, int>;
    std::priority_queue<Item, std::vector<Item>, std::greater<Item>> open;
    for (int v : sources)
        if (ok(v)) way[static_cast<size_t>(v)] = 0, open.emplace(0.0, v);
    while (!open.empty()) {
        const auto [g, v] = open.top();
        open.pop();
        if (g > way[static_cast<size_t>(v)]) continue;
        for (int j = next.begin(v); j < next.end(v); ++j) {
            const int u = next.items[static_cast<size_t>(j)];
            if (!ok(u)) continue;
            const double l = (V.row(v) - V.row(u)).norm();
            if (g + l < way[static_cast<size_t>(u)]) way[static_cast<size_t>(u)] = g + l, open.emplace(g + l, u);
        }
    }
    return way;
}

}  // namespace mofrag::geometry
