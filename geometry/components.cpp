#include "geometry/components.h"

#include <algorithm>
#include <numeric>

namespace mofrag::geometry {

namespace {

int find_root(std::vector<int>& parent, int a) {
    while (parent[static_cast<size_t>(a)] != a) {
        parent[static_cast<size_t>(a)] = parent[static_cast<size_t>(parent[static_cast<size_t>(a)])];
        a = parent[static_cast<size_t>(a)];
    }
    return a;
}

bool face_ok(const Eigen::MatrixX3i& F, Eigen::Index t, int vertex_count) {
    for (int k = 0; k < 3; ++k)
        if (F(t, k) < 0 || F(t, k) >= vertex_count) return false;
    return true;
}

}  // namespace

std::vector<int> vertex_components(int vertex_count, const Eigen::MatrixX3i& F, int* count) {
    const size_t nv = static_cast<size_t>(std::max(vertex_count, 0));
    std::vector<int> parent(nv);
    std::iota(parent.begin(), parent.end(), 0);
    std::vector<char> used(nv, 0);
    for (Eigen::Index f = 0; f < F.rows(); ++f) {
        if (!face_ok(F, f, vertex_count)) continue;
        for (int k = 0; k < 3; ++k) {
            used[static_cast<size_t>(F(f, k))] = 1;
            const int a = find_root(parent, F(f, 0)), b = find_root(parent, F(f, k));
            if (a != b) parent[static_cast<size_t>(b)] = a;
        }
    }
    std::vector<int> label(nv, -1), root_label(nv, -1);
    int n = 0;
    for (size_t v = 0; v < nv; ++v) {
        if (!used[v]) continue;
        int& c = root_label[static_cast<size_t>(find_root(parent, static_cast<int>(v)))];
        if (c < 0) c = n++;
        label[v] = c;
    }
    if (count) *count = n;
    return label;
}

std::vector<int> face_components(int vertex_count, const Eigen::MatrixX3i& F, int* count) {
    int n = 0;
    const std::vector<int> vertex_label = vertex_components(vertex_count, F, &n);
    std::vector<int> out(static_cast<size_t>(F.rows()), -1);
    std::vector<int> size(static_cast<size_t>(n), 0);
    for (Eigen::Index f = 0; f < F.rows(); ++f) {
        if (!face_ok(F, f, vertex_count)) continue;
        out[static_cast<size_t>(f)] = vertex_label[static_cast<size_t>(F(f, 0))];
        ++size[static_cast<size_t>(out[static_cast<size_t>(f)])];
    }
    // Relabel by decreasing size (ties: the component with the lower vertex first).
    std::vector<int> order(static_cast<size_t>(n));
    std::iota(order.begin(), order.end(), 0);
    std::stable_sort(order.begin(), order.end(),
                     [&](int a, int b) { return size[static_cast<size_t>(a)] > size[static_cast<size_t>(b)]; });
    std::vector<int> rank(static_cast<size_t>(n));
    for (size_t i = 0; i < order.size(); ++i) rank[static_cast<size_t>(order[i])] = static_cast<int>(i);
    for (int& c : out)
        if (c >= 0) c = rank[static_cast<size_t>(c)];
    if (count) *count = n;
    return out;
}

}  // namespace mofrag::geometry
