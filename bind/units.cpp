#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <utility>

#include "bind/detail/stages.h"
#include "core/error.h"

namespace mofrag::bind {

using detail::fmt;

double auto_mesh_units_mm(const Mesh& mesh, std::string* note) {
    const Eigen::Vector3d ext = mesh.V.colwise().maxCoeff() - mesh.V.colwise().minCoeff();
    const double e = ext.maxCoeff();
    // A head (with some neck) is 200–350 mm across its largest extent: the unit that puts
    // the mesh nearest 260 mm on a log scale.
    double best = 1, bd = INFINITY;
    const char* name = "mm";
    for (const auto& [s, n] : {std::pair{1.0, "mm"}, std::pair{10.0, "cm"}, std::pair{1000.0, "m"}}) {
        const double d = std::abs(std::log(e * s / 260.0));
        if (d < bd) {
            bd = d;
            best = s;
            name = n;
        }
    }
    if (note) *note = fmt("largest extent %.4g units", e) + ": " + name + fmt(" (%.0f mm)", e * best);
    return best;
}

namespace detail {

int symmetry_axis(const Eigen::MatrixX3d& V) {
    const Eigen::Vector3d centre = box_centre(V);
    Positions sample;
    {
        const Eigen::Index step = std::max<Eigen::Index>(1, V.rows() / 1500);
        sample.resize((V.rows() + step - 1) / step, 3);
        for (Eigen::Index i = 0, k = 0; i < V.rows(); i += step, ++k) sample.row(k) = V.row(i);
    }
    int lr_axis = 0;
    double lr_score = INFINITY;
    for (int a = 0; a < 3; ++a) {
        const double s = mirror_score(sample, centre, Eigen::Vector3d::Unit(a));
        if (s < lr_score) {
            lr_score = s;
            lr_axis = a;
        }
    }
    return lr_axis;
}

void face_axes(const Mesh& mesh_mm, int lr_axis, const Similarity& T, const BindOptions& o, BindResult& r) {
    // Face frame on the mesh: lateral = the symmetry axis; forward = the mean surface normal
    // under the markers; up = forward × lateral, signed by the jig (above the face) or else
    // the take's +z.
    Binding& b = r.binding;
    FaceLandmarks& L = r.landmarks;
    const Eigen::MatrixX3d N = vertex_normals(mesh_mm.V, mesh_mm.F);
    Eigen::Vector3d fwd = Eigen::Vector3d::Zero();
    for (const BoundMarker& bm : b.markers) fwd += N.row(bm.vertex).transpose();
    fwd(lr_axis) = 0;
    if (fwd.norm() < 1e-9) fwd = Eigen::Vector3d::Unit((lr_axis + 2) % 3);
    fwd.normalize();
    Eigen::Vector3d lat = Eigen::Vector3d::Unit(lr_axis);
    Eigen::Vector3d up = fwd.cross(lat).normalized();
    Eigen::Vector3d face_c = Eigen::Vector3d::Zero();
    for (const BoundMarker& bm : b.markers) face_c += bm.surface;
    face_c /= static_cast<double>(b.markers.size());
    double sign_vote = 0;
    std::string sign_note;
    if (!b.jig.empty()) {
        Eigen::Vector3d jc = Eigen::Vector3d::Zero();
        for (const JigMarker& jm : b.jig) jc += jm.rest;
        jc /= static_cast<double>(b.jig.size());
        sign_vote = (jc - face_c).dot(up);
        sign_note = "the jig is above the face";
    }
    if (std::abs(sign_vote) < 10) {
        sign_vote = (T.R * Eigen::Vector3d::UnitZ()).dot(up);
        sign_note = "the take's +z is up";
    }
    if (o.up_axis) {
        const int a = o.up_axis - 'x';
        if (a == lr_axis) throw UsageError(std::string("--up-axis ") + o.up_axis + " is the mesh's left-right axis");
        sign_vote = up(a) != 0 ? up(a) : 1;  // +axis is up
        sign_note = std::string("+") + o.up_axis + " is up (given)";
    }
    if (sign_vote < 0) {
        up = -up;
        lat = -lat;  // keep (lat, up, fwd) right-handed
    }
    int up_axis = 0;
    up.cwiseAbs().maxCoeff(&up_axis);
    b.up_axis = o.up_axis ? o.up_axis : axis_name(up_axis);
    r.up_note = std::string("up ") + (up(up_axis) < 0 ? "-" : "+") + axis_name(up_axis) + ", forward " +
                (fwd.cwiseAbs().maxCoeff() == std::abs(fwd(0)) ? (fwd(0) < 0 ? "-x" : "+x")
                 : fwd.cwiseAbs().maxCoeff() == std::abs(fwd(1)) ? (fwd(1) < 0 ? "-y" : "+y")
                                                                  : (fwd(2) < 0 ? "-z" : "+z")) +
                " (" + sign_note + ")";
    L.lateral = lat;
    L.up = up;
    L.forward = fwd;
}

}  // namespace detail

}  // namespace mofrag::bind
