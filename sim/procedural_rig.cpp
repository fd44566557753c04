// The embedded default face rig: a head generated from a few analytic pieces.
//
// The surface is a latitude/longitude grid on a deformed ellipsoid (rows of constant height
// y, columns of constant azimuth), sculpted by smooth bumps in face coordinates (x, y) that
// push the front of the head along z: brow ridge, eye sockets and eyeballs, nose, cheekbones,
// muzzle, lips, chin. One grid row runs exactly along the mouth line; across the mouth it is
// split in two (upper- and lower-lip copies of each vertex, joined only at the corners), so
// the lips are separate sheets and the mouth opens when the jaw turns.
#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>

#include "core/error.h"
#include "sim/face_rig.h"
#include "sim/detail/procedural.h"

namespace mofrag::sim {

namespace {

constexpr double kPi = 3.14159265358979323846;

double smoothstep(double e0, double e1, double x) {
    double t = std::clamp((x - e0) / (e1 - e0), 0.0, 1.0);
    return t * t * (3 - 2 * t);
}
double gauss(double x, double cx, double sx) {
    double d = (x - cx) / sx;
    return std::exp(-0.5 * d * d);
}
double gauss2(double x, double y, double cx, double cy, double sx, double sy) {
    return gauss(x, cx, sx) * gauss(y, cy, sy);
}

// Head proportions, mm (face coordinates: x to the subject's left, y up, z forward).
constexpr double kA = 74, kB = 118, kC = 96, kY0 = 8;  // ellipsoid semi-axes and centre height

// Forward displacement of the face surface at (x, y): every facial feature lives here.
double face_relief(double x, double y) {
    const double ym = kMouthY, wm = kMouthHalfWidth;
    const double ax = std::abs(x);
    double d = 0;
    // Brow ridge over each eye and a softer glabella.
    d += 5.0 * gauss2(ax, y, 30, 45, 15, 5.5);
    d += 2.5 * gauss2(x, y, 0, 41, 9, 6);
    // Eye sockets and the eyeballs sitting in them, with lids.
    d -= 11.0 * gauss2(ax, y, kEyeX, kEyeY, 14, 9.5);
    d += 8.5 * gauss2(ax, y, kEyeX, kEyeY - 0.5, 6.5, 5.5);
    d += 2.2 * gauss2(ax, y, kEyeX, kEyeY + 6, 10, 2.6);
    d += 1.2 * gauss2(ax, y, kEyeX, kEyeY - 7, 10, 2.5);
    // Nose: bridge from between the eyes to the tip, rounded underside, alae.
    {
        const double top = 34, tip = kNoseTipY, base = -15;
        double h = 0, w = 6;
        if (y <= top + 10 && y >= tip) {
            double s = std::clamp((top - y) / (top - tip), 0.0, 1.0);
            h = 3.5 + 21.0 * std::pow(s, 1.6);
            if (y > top) h = 3.5 * (1 - (y - top) / 10);
            w = 5.5 + 4.0 * s;
        } else if (y < tip && y > base) {
            double s = (tip - y) / (tip - base);
            h = 24.5 * std::sqrt(std::max(0.0, 1 - s * s));
            w = 9.5;
        }
        d += h * std::exp(-0.5 * std::pow(x / w, 2));
        d += 8.0 * gauss2(ax, y, 13, -8, 5.5, 4.5);
        d -= 2.0 * gauss2(ax, y, 19, -6, 3, 4);  // alar crease
    }
    // Cheekbones and the fold from the nose wing to the mouth corner.
    d += 7.0 * gauss2(ax, y, 46, 12, 14, 11);
    {
        // distance to the segment (17, -12) → (31, -44)
        Eigen::Vector2d a(17, -12), b(31, -44), p(ax, y);
        Eigen::Vector2d ab = b - a;
        double t = std::clamp((p - a).dot(ab) / ab.squaredNorm(), 0.0, 1.0);
        double dist = (p - (a + t * ab)).norm();
        d -= 2.2 * std::exp(-0.5 * std::pow(dist / 2.5, 2)) * (1 - 0.6 * t);
        d += 2.5 * std::exp(-0.5 * std::pow((ax - (a.x() + t * ab.x()) - 7) / 6, 2)) *
             gauss(y, -26, 14);
    }
    // Muzzle over the teeth, the lower face and chin.
    d += 9.0 * gauss2(x, y, 0, ym - 2, 25, 17);
    d += 15.0 * gauss2(x, y, 0, -74, 38, 15);
    d += 11.0 * gauss2(x, y, 0, kChinY, 16, 8.5);
    d -= 3.0 * gauss2(x, y, 0, ym - 15, 18, 3.2);  // mentolabial sulcus
    // Philtrum ridges.
    d += 0.5 * gauss2(ax, y, 4, ym + 15, 2.5, 4);
    // Lips: the upper lip curls in to the slit, the lower lip is fuller.
    {
        double lat = 1 - smoothstep(wm - 11, wm + 1, ax);
        double up = 5.0 * gauss(y, ym + 4.2, 2.9) + 1.2 * smoothstep(ym + 12, ym + 7, y) * (y > ym);
        double lo = 6.2 * gauss(y, ym - 5.0, 3.4);
        double slit = -2.5 * gauss(y, ym, 1.3);
        d += lat * (up + lo + slit);
    }
    return d;
}

// Vertical density of grid rows (more rows over the face).
double row_density(double phi) {
    return 1.0 + 2.2 * std::exp(-0.5 * std::pow((phi - 1.75) / 0.42, 2));
}
// Horizontal density of grid columns (more columns at the front).
double column_angle(double s) {  // s in [-1, 1)
    const double alpha = 0.6;
    return kPi * (s - alpha * std::sin(kPi * s) / kPi);
}

}  // namespace

ProceduralHead procedural_head() {
    const int nu = 180;  // columns around
    const int nv = 110;  // rows from top to bottom
    const double phi_min = 0.035, phi_max = kPi - 0.06;

    // Rows: equal steps of the cumulative density, then bent so one row lies on the mouth.
    std::vector<double> phi(nv);
    {
        const int fine = 4000;
        std::vector<double> cum(fine + 1, 0.0);
        for (int k = 1; k <= fine; ++k) {
            double p = phi_min + (phi_max - phi_min) * (k - 0.5) / fine;
            cum[k] = cum[k - 1] + row_density(p);
        }
        for (int j = 0; j < nv; ++j) {
            double target = cum[fine] * j / (nv - 1);
            int k = static_cast<int>(std::lower_bound(cum.begin(), cum.end(), target) - cum.begin());
            k = std::clamp(k, 1, fine);
            double f = (target - cum[k - 1]) / std::max(1e-12, cum[k] - cum[k - 1]);
            phi[j] = phi_min + (phi_max - phi_min) * (k - 1 + f) / fine;
        }
    }
    const double phi_mouth = std::acos((kMouthY - kY0) / kB);
    int jm = 0;
    for (int j = 0; j < nv; ++j)
        if (std::abs(phi[j] - phi_mouth) < std::abs(phi[jm] - phi_mouth)) jm = j;
    {
        const double old_m = phi[jm];
        for (int j = 1; j < nv - 1; ++j) {
            if (j <= jm)
                phi[j] = phi_min + (phi[j] - phi_min) * (phi_mouth - phi_min) / (old_m - phi_min);
            else
                phi[j] = phi_mouth + (phi[j] - old_m) * (phi_max - phi_mouth) / (phi_max - old_m);
        }
    }

    std::vector<double> theta(nu);
    for (int i = 0; i < nu; ++i) theta[i] = column_angle(-1.0 + 2.0 * i / nu);

    // Neck: below the jaw the rings blend into a cylinder under the skull.
    const double phi_neck0 = 2.42, phi_neck1 = 2.9;
    auto surface = [&](double th, double ph) {
        double y = kY0 + kB * std::cos(ph);
        double ring = std::sin(ph);
        double jaw_narrow = 1.0 - 0.30 * smoothstep(0, -95, y);
        double x = kA * ring * std::sin(th) * jaw_narrow;
        double z = kC * ring * std::cos(th);
        // Back of the head a little fuller, the neck side flatter.
        if (z < 0) z *= 1.05 - 0.15 * smoothstep(-20, -100, y);
        double front = smoothstep(5, 45, z);
        z += front * face_relief(x, y);
        // Ears on the sides.
        double side = smoothstep(45, 62, std::abs(x));
        double ear = 7.0 * gauss(z, -6, 11) * gauss(y, 10, 17) * side;
        x += (x > 0 ? 1 : -1) * ear;
        double t = smoothstep(phi_neck0, phi_neck1, ph);
        if (t > 0) {
            double y_top = kY0 + kB * std::cos(phi_neck0);
            double yn = y_top - (ph - phi_neck0) / (phi_max - phi_neck0) * (y_top + 190);
            Eigen::Vector3d neck(50 * std::sin(th), yn, -12 + 46 * std::cos(th));
            Eigen::Vector3d head(x, y, z);
            return Eigen::Vector3d((1 - t) * head + t * neck);
        }
        return Eigen::Vector3d(x, y, z);
    };

    ProceduralHead head;
    const int grid = nu * nv;
    std::vector<Eigen::Vector3d> V;
    V.reserve(grid + 64);
    for (int j = 0; j < nv; ++j)
        for (int i = 0; i < nu; ++i) V.push_back(surface(theta[i], phi[j]));
    std::vector<int> side(grid, 0);
    for (int j = 0; j < nv; ++j)
        for (int i = 0; i < nu; ++i) side[j * nu + i] = j < jm ? -1 : (j > jm ? 1 : 0);

    // Split the mouth row: columns strictly inside the corners get a lower-lip copy.
    std::vector<int> lower_copy(nu, -1);
    for (int i = 0; i < nu; ++i) {
        const Eigen::Vector3d& p = V[jm * nu + i];
        if (std::abs(p.x()) < kMouthHalfWidth && p.z() > 0) {
            lower_copy[i] = static_cast<int>(V.size());
            V.push_back(p);
            side.push_back(1);
            side[jm * nu + i] = -1;
        }
    }
    const int top = static_cast<int>(V.size());
    V.push_back(Eigen::Vector3d(0, kY0 + kB, 0));
    side.push_back(-1);
    const int bottom = static_cast<int>(V.size());
    {
        Eigen::Vector3d b = Eigen::Vector3d::Zero();
        for (int i = 0; i < nu; ++i) b += V[(nv - 1) * nu + i];
        b /= nu;
        b.y() -= 3;
        V.push_back(b);
        side.push_back(1);
    }

    std::vector<Eigen::Vector3i> F;
    F.reserve(2 * nu * nv);
    auto id = [&](int i, int j) { return j * nu + ((i + nu) % nu); };
    for (int j = 0; j + 1 < nv; ++j) {
        for (int i = 0; i < nu; ++i) {
            int a = id(i, j), b = id(i + 1, j), c = id(i, j + 1), d = id(i + 1, j + 1);
            if (j == jm) {  // faces below the mouth row use the lower-lip copies
                if (lower_copy[i] >= 0) a = lower_copy[i];
                if (lower_copy[(i + 1) % nu] >= 0) b = lower_copy[(i + 1) % nu];
            }
            F.emplace_back(a, c, b);
            F.emplace_back(b, c, d);
        }
    }
    for (int i = 0; i < nu; ++i) {
        F.emplace_back(top, id(i, 0), id(i + 1, 0));
        F.emplace_back(bottom, id(i + 1, nv - 1), id(i, nv - 1));
    }

    head.mesh.V.resize(static_cast<Eigen::Index>(V.size()), 3);
    for (size_t k = 0; k < V.size(); ++k) head.mesh.V.row(static_cast<Eigen::Index>(k)) = V[k].transpose();
    head.mesh.F.resize(static_cast<Eigen::Index>(F.size()), 3);
    for (size_t k = 0; k < F.size(); ++k) head.mesh.F.row(static_cast<Eigen::Index>(k)) = F[k].transpose();
    head.mesh.N = vertex_normals(head.mesh.V, head.mesh.F);
    head.side = Eigen::Map<Eigen::VectorXi>(side.data(), static_cast<Eigen::Index>(side.size()));
    head.mouth_row = jm;
    head.columns = nu;
    for (int i = 0; i < nu; ++i)
        if (lower_copy[i] >= 0) head.seam_upper.push_back(jm * nu + i), head.seam_lower.push_back(lower_copy[i]);

    // Mouth corners: the first shared mouth-row vertices beside the split.
    int left = -1, right = -1;
    for (int i = 0; i < nu; ++i) {
        if (lower_copy[i] >= 0) continue;
        const Eigen::Vector3d& p = V[jm * nu + i];
        if (p.z() <= 0) continue;
        if (p.x() > 0 && (left < 0 || p.x() < V[left].x())) left = jm * nu + i;
        if (p.x() < 0 && (right < 0 || p.x() > V[right].x())) right = jm * nu + i;
    }
    MOFRAG_ASSERT(left >= 0 && right >= 0);
    head.frame.mouth_left = V[left];
    head.frame.mouth_right = V[right];
    auto front_most = [&](double x, double y) {
        int best = -1;
        for (int k = 0; k < grid; ++k) {
            const Eigen::Vector3d& p = V[k];
            if (std::abs(p.x() - x) > 3 || std::abs(p.y() - y) > 3) continue;
            if (best < 0 || p.z() > V[best].z()) best = k;
        }
        MOFRAG_ASSERT(best >= 0);
        return V[best];
    };
    head.frame.nose_tip = front_most(0, kNoseTipY);
    head.frame.chin = front_most(0, kChinY);
    head.frame.eye_left = front_most(kEyeX, kEyeY);
    head.frame.eye_right = front_most(-kEyeX, kEyeY);
    return head;
}

namespace {

using Vec3 = Eigen::Vector3d;

struct ShapeContext {
    const Eigen::MatrixX3d& V;
    const Eigen::MatrixX3d& N;
    const Eigen::VectorXi& side;
};

// Regions of the face a shape moves, as weights 0..1 per vertex.
struct Regions {
    Eigen::VectorXd jaw, lip_upper, lip_lower, lip_lower_close, mouth, corner, front;
};

// How much a point turns with the jaw (0..1). `s` is the side of the mouth line (-1 upper,
// +1 lower); inside the mouth span the two lips are different sheets, so an offset by side
// separates them; it fades to nothing at the corners where the sheets join.
double jaw_weight(double x, double y, double z, double s) {
    const double ax = std::abs(x), out = std::max(0.0, ax - kMouthHalfWidth);
    const double split = 12.0 * (1 - smoothstep(kMouthHalfWidth - 6, kMouthHalfWidth, ax));
    const double yb = kMouthY + 0.55 * out;
    const double band = 4 + 0.35 * out;
    const double t = (yb - y + s * split) / band;
    return smoothstep(-1, 1, t) * smoothstep(-25, 15, z) * (1 - smoothstep(-100, -140, y));  // the neck stays
}

Regions regions(const ShapeContext& c) {
    const Eigen::Index n = c.V.rows();
    Regions r;
    for (auto* v : {&r.jaw, &r.lip_upper, &r.lip_lower, &r.lip_lower_close, &r.mouth, &r.corner, &r.front})
        v->setZero(n);
    const double ym = kMouthY, wm = kMouthHalfWidth;
    for (Eigen::Index k = 0; k < n; ++k) {
        const double x = c.V(k, 0), y = c.V(k, 1), z = c.V(k, 2), ax = std::abs(x);
        const double s = c.side(k);
        const double split = 12.0 * (1 - smoothstep(wm - 6, wm, ax));
        r.front(k) = smoothstep(10, 50, z);
        r.jaw(k) = jaw_weight(x, y, z, s);
        double tl = (ym - y + s * split) / 2.0;
        double lower = smoothstep(-1, 1, tl);
        double lat = std::exp(-std::pow(std::max(0.0, ax - wm + 4) / 9.0, 2));
        r.lip_upper(k) = (1 - lower) * gauss(y, ym, 8.0) * lat * r.front(k);
        r.lip_lower(k) = lower * gauss(y, ym, 9.0) * lat * r.front(k);
        // mouthClose undoes the part of the jaw motion the lower lip has beyond the upper lip
        // at the same x, so jawOpen + mouthClose brings the slit exactly shut.
        const double upper_at_seam = jaw_weight(x, ym, z, -1);
        r.lip_lower_close(k) = gauss(y, ym, 12.0) * std::max(0.0, r.jaw(k) - upper_at_seam) /
                               std::max(1e-9, r.jaw(k));
        r.mouth(k) = std::exp(-std::pow(ax / (wm + 14), 4)) * gauss(y, ym, 16) * r.front(k);
        double cx = ax < wm ? (wm - ax) / 16 : (ax - wm) / 13;
        r.corner(k) = std::exp(-cx * cx) * gauss(y, ym, 11) * r.front(k);
    }
    return r;
}

double left_side(double x) { return smoothstep(-6, 6, x); }

}  // namespace

FaceRig procedural_rig() {
    ProceduralHead head = procedural_head();
    FaceRig rig;
    rig.name = "procedural";
    rig.neutral = head.mesh;
    const Eigen::MatrixX3d& V = rig.neutral.V;
    const Eigen::MatrixX3d& N = rig.neutral.N;
    const Eigen::Index n = V.rows();
    ShapeContext ctx{V, N, head.side};
    Regions R = regions(ctx);

    auto add = [&](const std::string& name, auto&& fn) {
        Eigen::MatrixX3d D(n, 3);
        for (Eigen::Index k = 0; k < n; ++k) {
            Vec3 p = V.row(k).transpose();
            D.row(k) = fn(k, p).transpose();
        }
        rig.shape_names.push_back(name);
        rig.shape_deltas.push_back(std::move(D));
    };

    // jawOpen: rotation about the hinge axis (x axis through the jaw joints) by 0.36 rad.
    const Vec3 hinge(0, -4, 6);
    const Eigen::Matrix3d jaw_rot = Eigen::AngleAxisd(0.36, Vec3::UnitX()).toRotationMatrix();
    Eigen::MatrixX3d jaw(n, 3);
    for (Eigen::Index k = 0; k < n; ++k) {
        Vec3 p = V.row(k).transpose();
        jaw.row(k) = (R.jaw(k) * (jaw_rot * (p - hinge) + hinge - p)).transpose();
    }
    rig.shape_names.push_back("jawOpen");
    rig.shape_deltas.push_back(jaw);
    add("jawForward", [&](Eigen::Index k, const Vec3&) -> Vec3 { return Vec3(0, 0, 6.0 * R.jaw(k)); });
    add("jawLeft", [&](Eigen::Index k, const Vec3&) -> Vec3 { return Vec3(6.0 * R.jaw(k), 0, 0); });
    add("jawRight", [&](Eigen::Index k, const Vec3&) -> Vec3 { return Vec3(-6.0 * R.jaw(k), 0, 0); });
    // mouthClose: used with jawOpen, brings the lower lip back up to the upper lip.
    add("mouthClose", [&](Eigen::Index k, const Vec3&) -> Vec3 {
        Vec3 j = jaw.row(k).transpose();
        return Vec3(-R.lip_lower_close(k) * j);
    });
    add("mouthFunnel", [&](Eigen::Index k, const Vec3& p) -> Vec3 {
        return Vec3(-0.12 * p.x() * R.mouth(k), 2.5 * R.lip_upper(k) - 2.5 * R.lip_lower(k),
                    6.0 * (R.lip_upper(k) + R.lip_lower(k)) + 2.0 * R.mouth(k));
    });
    add("mouthPucker", [&](Eigen::Index k, const Vec3& p) -> Vec3 {
        double inward = std::exp(-std::pow(std::max(0.0, std::abs(p.x()) - kMouthHalfWidth) / 10, 2)) *
                        gauss(p.y(), kMouthY, 12) * R.front(k);
        return Vec3(-0.35 * p.x() * inward, -1.0 * R.lip_upper(k) + 1.0 * R.lip_lower(k),
                    9.0 * (R.lip_upper(k) + R.lip_lower(k)) + 3.0 * R.mouth(k));
    });
    for (int sgn : {+1, -1}) {
        const std::string lr = sgn > 0 ? "_L" : "_R";
        auto sidew = [sgn](const Vec3& p) { return sgn > 0 ? left_side(p.x()) : 1 - left_side(p.x()); };
        add("mouthSmile" + lr, [&, sgn](Eigen::Index k, const Vec3& p) -> Vec3 {
            double w = sidew(p);
            double cheek = 3.0 * gauss2(sgn * p.x(), p.y(), 40, -8, 12, 12) * R.front(k);
            return Vec3(w * (sgn * 5.0 * R.corner(k)), w * (7.0 * R.corner(k) + cheek),
                        w * (-3.0 * R.corner(k) + 1.0 * cheek));
        });
        add("mouthStretch" + lr, [&, sgn](Eigen::Index k, const Vec3& p) -> Vec3 {
            double w = sidew(p) * R.corner(k);
            return Vec3(w * sgn * 7.0, -3.0 * w, -2.0 * w);
        });
        add("mouthFrown" + lr, [&](Eigen::Index k, const Vec3& p) -> Vec3 {
            return Vec3(0, -6.0 * sidew(p) * R.corner(k), 0);
        });
        add("mouthDimple" + lr, [&, sgn](Eigen::Index k, const Vec3& p) -> Vec3 {
            double w = sidew(p) * R.corner(k);
            return Vec3(sgn * 3.0 * w, 0, -3.0 * w);
        });
        add("mouthPress" + lr, [&](Eigen::Index k, const Vec3& p) -> Vec3 {
            double w = sidew(p);
            return Vec3(0, w * (-2.0 * R.lip_upper(k) + 2.0 * R.lip_lower(k)),
                        -1.5 * w * (R.lip_upper(k) + R.lip_lower(k)));
        });
        add("mouthLowerDown" + lr, [&](Eigen::Index k, const Vec3& p) -> Vec3 {
            double w = sidew(p) * R.lip_lower(k);
            return Vec3(0, -6.0 * w, 1.0 * w);
        });
        add("mouthUpperUp" + lr, [&](Eigen::Index k, const Vec3& p) -> Vec3 {
            double w = sidew(p) * R.lip_upper(k);
            return Vec3(0, 5.0 * w, 1.0 * w);
        });
        add("browDown" + lr, [&, sgn](Eigen::Index k, const Vec3& p) -> Vec3 {
            double w = gauss2(sgn * p.x(), p.y(), 28, 46, 15, 8) * R.front(k);
            return Vec3(-sgn * 2.0 * w, -5.0 * w, 0);
        });
        add("browOuterUp" + lr, [&, sgn](Eigen::Index k, const Vec3& p) -> Vec3 {
            return Vec3(0, 6.0 * gauss2(sgn * p.x(), p.y(), 40, 46, 11, 9) * R.front(k), 0);
        });
        add("cheekSquint" + lr, [&, sgn](Eigen::Index k, const Vec3& p) -> Vec3 {
            return Vec3(0, 3.0 * gauss2(sgn * p.x(), p.y(), 40, 12, 11, 9) * R.front(k), 0);
        });
        add("noseSneer" + lr, [&, sgn](Eigen::Index k, const Vec3& p) -> Vec3 {
            return Vec3(0, 3.0 * gauss2(sgn * p.x(), p.y(), 12, 2, 6, 8) * R.front(k), 0);
        });
    }
    add("mouthRollLower", [&](Eigen::Index k, const Vec3&) -> Vec3 { return Vec3(0, 3.0, -5.0) * R.lip_lower(k); });
    add("mouthRollUpper", [&](Eigen::Index k, const Vec3&) -> Vec3 { return Vec3(0, -3.0, -5.0) * R.lip_upper(k); });
    add("mouthShrugLower", [&](Eigen::Index k, const Vec3& p) -> Vec3 {
        double chin = gauss2(p.x(), p.y(), 0, kChinY + 4, 18, 12) * R.front(k);
        return Vec3(Vec3(0, 4.0, 2.0) * R.lip_lower(k) + Vec3(0, 2.0, 2.0) * chin);
    });
    add("mouthShrugUpper", [&](Eigen::Index k, const Vec3&) -> Vec3 { return Vec3(0, 3.0, 1.0) * R.lip_upper(k); });
    add("mouthLeft", [&](Eigen::Index k, const Vec3&) -> Vec3 { return Vec3(8.0 * R.mouth(k), 0, 0); });
    add("mouthRight", [&](Eigen::Index k, const Vec3&) -> Vec3 { return Vec3(-8.0 * R.mouth(k), 0, 0); });
    add("browInnerUp", [&](Eigen::Index k, const Vec3& p) -> Vec3 {
        return Vec3(0, 7.0 * gauss2(std::abs(p.x()), p.y(), 13, 45, 10, 8) * R.front(k), 0);
    });
    add("cheekPuff", [&](Eigen::Index k, const Vec3& p) -> Vec3 {
        double w = gauss2(std::abs(p.x()), p.y(), 44, -26, 14, 14) * R.front(k);
        Vec3 nrm = N.row(k).transpose();
        return Vec3(9.0 * w * nrm);
    });

    Eigen::VectorXd lower_jaw = R.jaw;
    rig.layout = place_layout(rig.neutral, head.frame, lower_jaw, &rig.jig_rest);
    return rig;
}

}  // namespace mofrag::sim
