#include "align/dtw.h"

#include <algorithm>
#include <cstdint>
#include <limits>

namespace mofrag::align {

WarpPath dtw_path(const Eigen::MatrixXf& ref, const Eigen::MatrixXf& rec, const std::vector<BandRow>& band) {
    WarpPath out;
    const int R = static_cast<int>(ref.rows()), Q = static_cast<int>(rec.rows());
    if (R == 0 || Q == 0 || static_cast<int>(band.size()) != R) return out;
    constexpr float inf = std::numeric_limits<float>::infinity();
    std::vector<int> lo(static_cast<size_t>(R)), hi(static_cast<size_t>(R));
    std::vector<size_t> offset(static_cast<size_t>(R) + 1, 0);
    for (int i = 0; i < R; ++i) {
        lo[static_cast<size_t>(i)] = std::clamp(band[static_cast<size_t>(i)].lo, 0, Q - 1);
        hi[static_cast<size_t>(i)] = std::clamp(band[static_cast<size_t>(i)].hi, 0, Q - 1);
        if (i == 0) lo[0] = 0;
        if (i == R - 1) hi[static_cast<size_t>(i)] = Q - 1;
        const int width = std::max(0, hi[static_cast<size_t>(i)] - lo[static_cast<size_t>(i)] + 1);
        offset[static_cast<size_t>(i) + 1] = offset[static_cast<size_t>(i)] + static_cast<size_t>(width);
    }
    std::vector<float> D(offset.back(), inf);
    std::vector<std::uint8_t> step(offset.back(), 0);  // 0 diagonal, 1 from (i-1, j), 2 from (i, j-1)
    auto at = [&](int i, int j) -> float {
        if (i < 0 || j < lo[static_cast<size_t>(i)] || j > hi[static_cast<size_t>(i)]) return inf;
        return D[offset[static_cast<size_t>(i)] + static_cast<size_t>(j - lo[static_cast<size_t>(i)])];
    };
    for (int i = 0; i < R; ++i) {
        for (int j = lo[static_cast<size_t>(i)]; j <= hi[static_cast<size_t>(i)]; ++j) {
            const float d = (ref.row(i) - rec.row(j)).norm();
            const size_t k = offset[static_cast<size_t>(i)] + static_cast<size_t>(j - lo[static_cast<size_t>(i)]);
            if (i == 0 && j == 0) {
                D[k] = d;
                continue;
            }
            const float diag = (i > 0 && j > 0) ? at(i - 1, j - 1) + 2 * d : inf;
            const float up = i > 0 ? at(i - 1, j) + d : inf;
            const float left_ok = j > lo[static_cast<size_t>(i)] ? D[k - 1] + d : inf;
            float best = diag;
            std::uint8_t s = 0;
            if (up < best) best = up, s = 1;
            if (left_ok < best) best = left_ok, s = 2;
            D[k] = best;
            step[k] = s;
        }
    }
    const float total = at(R - 1, Q - 1);
    if (!(total < inf)) return out;
    std::vector<double> sum(static_cast<size_t>(R), 0);
    std::vector<int> count(static_cast<size_t>(R), 0);
    int i = R - 1, j = Q - 1, length = 0;
    for (;;) {
        sum[static_cast<size_t>(i)] += j;
        ++count[static_cast<size_t>(i)];
        ++length;
        if (i == 0 && j == 0) break;
        const std::uint8_t s =
            step[offset[static_cast<size_t>(i)] + static_cast<size_t>(j - lo[static_cast<size_t>(i)])];
        if (s == 0) --i, --j;
        else if (s == 1) --i;
        else --j;
        if (i < 0 || j < 0) return out;
    }
    out.rec_of_ref.resize(static_cast<size_t>(R));
    for (int r = 0; r < R; ++r) out.rec_of_ref[static_cast<size_t>(r)] = sum[static_cast<size_t>(r)] / std::max(1, count[static_cast<size_t>(r)]);
    out.cost_per_step = total / std::max(1, length);
    out.ok = true;
    return out;
}

}  // namespace mofrag::align
