#include "core/take.h"

namespace mofrag {

std::vector<std::string> reorder_markers(Take& take, const MarkerLayout& layout) {
    const std::vector<int> map = name_mapping(take.layout, layout);
    std::vector<std::string> missing;
    for (int i = 0; i < layout.size(); ++i)
        if (map[static_cast<size_t>(i)] < 0) missing.push_back(layout[i].name);
    for (auto& f : take.frames) {
        MarkerFrame g(layout.size());
        g.index = f.index;
        g.source_time_s = f.source_time_s;
        g.receive_time_s = f.receive_time_s;
        g.timecode = f.timecode;
        for (int i = 0; i < layout.size(); ++i) {
            const int j = map[static_cast<size_t>(i)];
            if (j < 0) continue;
            g.P.row(i) = f.P.row(j);
            g.state[static_cast<size_t>(i)] = f.state[static_cast<size_t>(j)];
            g.residual[i] = f.residual[j];
        }
        f = std::move(g);
    }
    take.layout = layout;
    return missing;
}

}  // namespace mofrag
