#include "sim/face_rig.h"

#include <algorithm>
#include <array>
#include <cmath>

#include "core/error.h"

namespace mofrag::sim {

std::optional<int> FaceRig::shape_index(const std::string& n) const {
    for (size_t k = 0; k < shape_names.size(); ++k)
        if (shape_names[k] == n) return static_cast<int>(k);
    return std::nullopt;
}

Eigen::VectorXd weight_vector(const FaceRig& rig, const ArkitWeights& weights) {
    Eigen::VectorXd w = Eigen::VectorXd::Zero(rig.shape_count());
    for (const auto& [name, value] : weights) {
        auto k = rig.shape_index(name);
        if (!k) {
            std::string known;
            for (size_t i = 0; i < rig.shape_names.size() && i < 8; ++i)
                known += (i ? ", " : "") + rig.shape_names[i];
            throw Error("rig '" + rig.name + "' has no shape named '" + name + "' (it has " +
                        std::to_string(rig.shape_count()) + " shapes: " + known +
                        (rig.shape_count() > 8 ? ", …)" : ")"));
        }
        if (!std::isfinite(value)) throw Error("weight of shape '" + name + "' is not finite");
        w(*k) = value;
    }
    return w;
}

Eigen::MatrixX3d posed_vertices(const FaceRig& rig, const Eigen::VectorXd& w) {
    MOFRAG_ASSERT(w.size() == rig.shape_count());
    Eigen::MatrixX3d V = rig.neutral.V;
    for (int k = 0; k < rig.shape_count(); ++k)
        if (w(k) != 0) V += w(k) * rig.shape_deltas[static_cast<size_t>(k)];
    return V;
}

Eigen::MatrixX3d posed_vertices(const FaceRig& rig, const ArkitWeights& weights) {
    return posed_vertices(rig, weight_vector(rig, weights));
}

void marker_positions(const FaceRig& rig, const Eigen::VectorXd& w, Positions& out) {
    MOFRAG_ASSERT(w.size() == rig.shape_count());
    const int n = rig.layout.size();
    if (out.rows() != n) out.resize(n, 3);
    int jig = 0;
    for (int i = 0; i < n; ++i) {
        const MarkerInfo& m = rig.layout[i];
        if (!m.vertex) {
            MOFRAG_ASSERT(jig < rig.jig_rest.rows());
            out.row(i) = rig.jig_rest.row(jig++);
            continue;
        }
        const Eigen::Index v = *m.vertex;
        Eigen::RowVector3d p = rig.neutral.V.row(v);
        for (int k = 0; k < rig.shape_count(); ++k)
            if (w(k) != 0) p += w(k) * rig.shape_deltas[static_cast<size_t>(k)].row(v);
        out.row(i) = p;
    }
}

Positions marker_positions(const FaceRig& rig, const ArkitWeights& weights) {
    Positions P;
    marker_positions(rig, weight_vector(rig, weights), P);
    return P;
}

// ---------------------------------------------------------------------------------------
// Automatic marker placement.

namespace {

enum class LipSide { Any, Upper, Lower };

struct Entry {
    std::string name;
    MarkerGroup group;
    double x, y;
    LipSide lip;
};

std::vector<Entry> layout_entries() {
    const double m = -36;  // mouth slit height
    std::vector<Entry> e;
    auto one = [&](std::string n, MarkerGroup g, double x, double y, LipSide lip = LipSide::Any) {
        e.push_back({std::move(n), g, x, y, lip});
    };
    auto both = [&](const std::string& n, MarkerGroup g, double x, double y, LipSide lip = LipSide::Any) {
        e.push_back({n + "L", g, x, y, lip});
        e.push_back({n + "R", g, -x, y, lip});
    };
    using G = MarkerGroup;
    // Forehead row and a second row above the brows.
    one("FH0", G::Forehead, 0, 100);
    one("FH1", G::Forehead, 0, 88);
    both("FH2", G::Forehead, 24, 85);
    both("FH3", G::Forehead, 46, 78);
    one("FH4", G::Forehead, 0, 66);
    both("FH5", G::Forehead, 22, 64);
    // Brows: inner, middle, outer.
    both("BR1", G::Brow, 14, 51);
    both("BR2", G::Brow, 30, 54);
    both("BR3", G::Brow, 46, 49);
    // Nose: bridge, dorsum, tip, sides, alae.
    one("NB", G::Nose, 0, 32);
    one("NM", G::Nose, 0, 14);
    one("NT", G::Nose, 0, -6);
    both("NS", G::Nose, 10, 18);
    both("NA", G::Nose, 15, -9);
    // Cheeks.
    both("CK1", G::Cheek, 30, 6);
    both("CK2", G::Cheek, 48, 12);
    both("CK3", G::Cheek, 56, -8);
    both("CK4", G::Cheek, 42, -16);
    // Nasolabial folds (cheek group: they move with the cheeks).
    both("NL1", G::Cheek, 22, -16);
    both("NL2", G::Cheek, 28, -26);
    both("NL3", G::Cheek, 33, m);
    // Upper lip: philtrum and seven along the vermilion.
    one("UL0", G::LipUpper, 0, m + 14, LipSide::Upper);
    one("UL1", G::LipUpper, 0, m + 5.5, LipSide::Upper);
    both("UL2", G::LipUpper, 8, m + 5, LipSide::Upper);
    both("UL3", G::LipUpper, 16, m + 4.2, LipSide::Upper);
    both("UL4", G::LipUpper, 24, m + 3, LipSide::Upper);
    // Lower lip: seven along the vermilion and one below it.
    one("LL1", G::LipLower, 0, m - 7, LipSide::Lower);
    both("LL2", G::LipLower, 8, m - 6.8, LipSide::Lower);
    both("LL3", G::LipLower, 16, m - 6, LipSide::Lower);
    both("LL4", G::LipLower, 23.5, m - 5, LipSide::Lower);
    one("LL0", G::LipLower, 0, m - 16, LipSide::Lower);
    // Chin.
    one("CH1", G::Chin, 0, -62);
    one("CH2", G::Chin, 0, -78);
    both("CH3", G::Chin, 15, -70);
    both("CH4", G::Chin, 26, -52);
    // Jaw line from the chin to the jaw angle.
    both("JW1", G::Jaw, 30, -72);
    both("JW2", G::Jaw, 46, -60);
    both("JW3", G::Jaw, 58, -42);
    both("JW4", G::Jaw, 64, -22);
    return e;
}

// Head jig: seven markers on a rigid frame above and in front of the forehead, procedural
// mesh coordinates (asymmetric so its orientation is unambiguous).
constexpr std::array<std::array<double, 3>, 7> kJig{{{0, 150, 80},
                                                     {44, 140, 70},
                                                     {-44, 140, 70},
                                                     {72, 124, 40},
                                                     {-72, 124, 40},
                                                     {24, 166, 42},
                                                     {-34, 164, 40}}};
constexpr std::array<const char*, 7> kJigNames{"JIG1", "JIG2", "JIG3", "JIG4", "JIG5", "JIG6", "JIG7"};

// Procedural landmark values the template is drawn on.
constexpr double kTplEyeX = 32, kTplEyeY = 28, kTplNoseY = -6, kTplMouthY = -36,
                 kTplMouthHalf = 25, kTplChinY = -80, kTplForeheadZ = 71;

struct FrameMap {
    std::array<double, 4> src{kTplChinY, kTplMouthY, kTplNoseY, kTplEyeY};
    std::array<double, 4> dst{};
    double sx_lower = 1, sx_upper = 1, cx_lower = 0, cx_upper = 0;

    explicit FrameMap(const FaceFrame& f) {
        const double mouth_y = 0.5 * (f.mouth_left.y() + f.mouth_right.y());
        const double eye_y = 0.5 * (f.eye_left.y() + f.eye_right.y());
        dst = {f.chin.y(), mouth_y, f.nose_tip.y(), eye_y};
        sx_lower = 0.5 * std::abs(f.mouth_left.x() - f.mouth_right.x()) / kTplMouthHalf;
        sx_upper = 0.5 * std::abs(f.eye_left.x() - f.eye_right.x()) / kTplEyeX;
        cx_lower = 0.5 * (f.mouth_left.x() + f.mouth_right.x());
        cx_upper = 0.5 * (f.eye_left.x() + f.eye_right.x());
    }
    double y(double ys) const {
        int k = 0;
        if (ys > src[2]) k = 2;
        else if (ys > src[1]) k = 1;
        return dst[k] + (ys - src[k]) * (dst[k + 1] - dst[k]) / (src[k + 1] - src[k]);
    }
    double blend(double ys) const {
        return std::clamp((ys - kTplMouthY) / (kTplEyeY - kTplMouthY), 0.0, 1.0);
    }
    double x(double xs, double ys) const {
        double b = blend(ys);
        return (1 - b) * (cx_lower + xs * sx_lower) + b * (cx_upper + xs * sx_upper);
    }
    double scale(double ys) const {
        double b = blend(ys);
        return (1 - b) * sx_lower + b * sx_upper;
    }
};

}  // namespace

MarkerLayout place_layout(const Mesh& mesh, const FaceFrame& frame, const Eigen::VectorXd& lower_jaw,
                          Positions* jig_rest) {
    const FrameMap map(frame);
    const Eigen::MatrixX3d& V = mesh.V;
    const Eigen::Index n = V.rows();
    const bool have_jaw = lower_jaw.size() == n;
    MarkerLayout layout;
    std::vector<int> used;
    for (const Entry& e : layout_entries()) {
        const double tx = map.x(e.x, e.y), ty = map.y(e.y);
        // The vertex nearest the target in x, y among those on the outer surface there
        // (within a few mm of the front-most one: not the mouth's inside or the teeth).
        int best = -1;
        auto allowed = [&](Eigen::Index k) {
            if (have_jaw && e.lip == LipSide::Upper && lower_jaw(k) > 0.3) return false;
            if (have_jaw && e.lip == LipSide::Lower && lower_jaw(k) < 0.6) return false;
            return true;
        };
        for (double radius : {2.5, 4.0, 6.0, 10.0}) {
            const double r = radius * map.scale(e.y);
            double zmax = -1e300;
            for (Eigen::Index k = 0; k < n; ++k) {
                const double dx = V(k, 0) - tx, dy = V(k, 1) - ty;
                if (dx * dx + dy * dy <= r * r && allowed(k)) zmax = std::max(zmax, V(k, 2));
            }
            double best_d = 1e300;
            for (Eigen::Index k = 0; k < n; ++k) {
                const double dx = V(k, 0) - tx, dy = V(k, 1) - ty, d = dx * dx + dy * dy;
                if (d > r * r || V(k, 2) < zmax - 4.0 * map.scale(e.y) || !allowed(k)) continue;
                if (d < best_d) best_d = d, best = static_cast<int>(k);
            }
            if (best >= 0) break;
        }
        if (best < 0)
            throw Error("cannot place marker " + e.name + ": no mesh vertex near (" + std::to_string(tx) +
                        ", " + std::to_string(ty) + ") mm; give a layout file");
        layout.add({e.name, e.group, best});
        used.push_back(best);
    }
    // The jig follows the forehead: same scale, placed relative to the mapped forehead.
    const auto fh = layout.index_of("FH1");
    MOFRAG_ASSERT(fh.has_value());
    const double fz = V(*layout[*fh].vertex, 2);
    const double s = map.scale(100);
    Positions jig(static_cast<Eigen::Index>(kJig.size()), 3);
    for (size_t k = 0; k < kJig.size(); ++k) {
        const auto& p = kJig[k];
        jig.row(static_cast<Eigen::Index>(k)) << map.x(p[0], p[1]), map.y(p[1]), fz + (p[2] - kTplForeheadZ) * s;
        layout.add({kJigNames[k], MarkerGroup::Jig, std::nullopt});
    }
    if (jig_rest) *jig_rest = jig;
    return layout;
}

Positions jig_template(double cx, double y0, double z0, double scale) {
    Positions jig(static_cast<Eigen::Index>(kJig.size()), 3);
    for (size_t k = 0; k < kJig.size(); ++k)
        jig.row(static_cast<Eigen::Index>(k)) << cx + kJig[k][0] * scale, y0 + kJig[k][1] * scale, z0 + kJig[k][2] * scale;
    return jig;
}

std::string jig_name(int k) { return kJigNames[static_cast<size_t>(k)]; }

}  // namespace mofrag::sim
