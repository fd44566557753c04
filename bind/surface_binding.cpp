#include <Eigen/Dense>
#include <algorithm>
#include <cmath>

#include "bind/detail/stages.h"

namespace mofrag::bind::detail {

void bind_to_surface(const Take& take, const MarkerFrame& nf, const MarkerSets& ms, const FitOutcome& fit,
                     Binding& b) {
    // Rigid placement of the actor in mesh space: the similarity without its scale, about
    // the face markers' centroid (head space as the live engine makes it from jig_rest).
    const Similarity& T = fit.best.T;
    const Eigen::Vector3d t_rigid = T.apply(fit.cx) - T.R * fit.cx;
    auto rigid = [&](const Eigen::Vector3d& x) -> Eigen::Vector3d { return T.R * x + t_rigid; };
    for (const int row : ms.face_rows) {
        const Eigen::Vector3d x = nf.P.row(row).transpose();
        const SurfaceIndex::Hit h = fit.surface->closest(T.apply(x));
        BoundMarker bm;
        bm.name = take.layout[row].name;
        bm.vertex = h.vertex;
        bm.distance_mm = h.distance;
        bm.head = rigid(x);
        bm.surface = h.point;
        b.markers.push_back(bm);
    }
    for (int j : ms.jig) b.jig.push_back({take.layout[j].name, rigid(nf.P.row(j).transpose())});
}

void flag_markers(double flag_mm, BindResult& r) {
    std::vector<double> dist;
    for (const BoundMarker& bm : r.binding.markers) {
        dist.push_back(bm.distance_mm);
        if (bm.distance_mm > flag_mm) r.flagged.push_back(bm.name);
    }
    r.median_mm = median(dist);
    r.max_mm = *std::max_element(dist.begin(), dist.end());
    double ss = 0;
    for (double d : dist) ss += d * d;
    r.rms_mm = std::sqrt(ss / static_cast<double>(dist.size()));
}

}  // namespace mofrag::bind::detail
