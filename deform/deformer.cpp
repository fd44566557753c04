#include "deform/deformer.h"

#include <cmath>

#include "core/error.h"
#include "deform/baselines.h"
#include "deform/bids.h"
#include "deform/triangulation.h"

namespace mofrag::deform {

Deformer::~Deformer() = default;

std::string_view method_name(Method m) {
    switch (m) {
        case Method::Bids: return "bids";
        case Method::Rbf: return "rbf";
        case Method::Linear: return "linear";
    }
    return "bids";
}

std::optional<Method> method_from_name(std::string_view name) {
    for (Method m : {Method::Bids, Method::Rbf, Method::Linear})
        if (method_name(m) == name) return m;
    return std::nullopt;
}

bool DeformOptions::valid(std::string* why) const {
    auto fail = [&](const std::string& m) { if (why) *why = m; return false; };
    if (!(falloff_start >= 0)) return fail("falloff_start must be >= 0");
    if (!(falloff_end > falloff_start)) return fail("falloff_end must be greater than falloff_start");
    if (projection_samples < 2 || projection_samples > 64) return fail("projection_samples must be in 2..64");
    if (projection_candidates < 1 || projection_candidates > 256) return fail("projection_candidates must be in 1..256");
    if (newton_iterations < 1) return fail("newton_iterations must be >= 1");
    if (!(orientation_weight >= 0)) return fail("orientation_weight must be >= 0");
    if (!(sliver_angle_deg >= 0 && sliver_angle_deg < 60)) return fail("sliver_angle_deg must be in [0, 60)");
    if (rbf_exponent != 1 && rbf_exponent != 3) return fail("rbf_exponent must be 1 or 3");
    if (threads < 0) return fail("threads must be >= 0");
    return true;
}

std::unique_ptr<Deformer> make_deformer(Method method, const Mesh& neutral, const MarkerLayout& layout,
                                        const Positions& rest, const DeformOptions& options) {
    std::string why;
    if (!options.valid(&why)) throw Error("deform options: " + why);
    const std::string mp = mesh_problem(neutral);
    if (!mp.empty()) throw Error("deform: " + mp);
    if (layout.size() != rest.rows())
        throw Error("deform: layout has " + std::to_string(layout.size()) + " markers but " +
                    std::to_string(rest.rows()) + " rest positions were given");
    for (Eigen::Index i = 0; i < rest.rows(); ++i)
        if (!rest.row(i).allFinite())
            throw Error("deform: rest position of marker " + layout[static_cast<int>(i)].name + " is not finite");
    // Outward direction of the face: the mesh normals nearest to the markers.
    const Eigen::MatrixX3d N = neutral.N.rows() == neutral.V.rows() ? neutral.N : vertex_normals(neutral.V, neutral.F);
    Eigen::Vector3d outward = Eigen::Vector3d::Zero();
    for (Eigen::Index i = 0; i < rest.rows(); ++i) {
        Eigen::Index v = 0;
        (neutral.V.rowwise() - rest.row(i)).rowwise().squaredNorm().minCoeff(&v);
        outward += N.row(v).transpose();
    }
    if (method == Method::Rbf) {
        face_parameterization(rest);  // rejects collinear markers with a clear message
        return std::make_unique<RbfDeformer>(neutral, rest, options);
    }
    TriangulationOptions to;
    to.sliver_angle_deg = options.sliver_angle_deg;
    const ControlTriangulation t = control_triangulation(layout, rest, to, outward);
    if (method == Method::Linear) return std::make_unique<LinearDeformer>(neutral, t, rest, options, &layout);
    return std::make_unique<BidsDeformer>(neutral, t, rest, options, &layout);
}

}  // namespace mofrag::deform
