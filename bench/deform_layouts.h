#pragma once
// The broad deformation benchmark shared by bench_deform_layouts and the CI gate
// (tests/live/test_face_layouts.cpp): seeded random marker layouts on two faces with known
// expression shapes (the ICT FaceKit and the procedural rig), each bound as `mofrag bind`
// binds a studio's markers (one mesh vertex per marker, a warp from the markers' own
// positions, 0-3 mm off the skin, onto those vertices, the rigid parts found on the mesh, the
// head band's rest when there is one) and driven through live::Face, the product's face stage,
// frame by frame through ramps into and out of the ARKit expressions and a speech-like blend
// of jaw and lip shapes. Measured: the vertex error against the true shapes (face area and
// lips: mean, 99th percentile, max) and pops (a vertex moving more in one frame than 3 × the
// largest marker step + 1 mm, in head space = mesh space).
#include <Eigen/Core>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "core/marker_frame.h"
#include "core/marker_layout.h"
#include "core/mesh.h"
#include "deform/deformer.h"
#include "deform/face_binding.h"
#include "deform/face_parts.h"
#include "deform/projection.h"
#include "deform/retarget.h"
#include "core/take.h"
#include "live/engine.h"
#include "live/face.h"
#include "live/offline.h"
#include "sim/face_rig.h"

namespace mofrag::bench {

/// The deformer's switches both face benchmarks take (`--unfold`, `--no-lip-sides`, …): sets
/// the one `flag` names and returns true, or returns false for any other argument.
inline bool deform_switch(const std::string& flag, deform::DeformOptions& o) {
    if (flag == "--no-unfold") o.unfold = false;
    else if (flag == "--unfold") o.unfold = true;
    else if (flag == "--no-lip-sides") o.lip_sides = false;
    else if (flag == "--no-other-lip-fallback") o.other_lip_fallback = false;
    else if (flag == "--no-mouth-inside") o.mouth_inside = false;
    else if (flag == "--no-mouth-strip") o.mouth_strip = false;
    else if (flag == "--no-jig-head-space") o.jig_head_space = false;
    else return false;
    return true;
}

/// A face with known expressions, and where markers may go on it.
struct Subject {
    std::string name;
    sim::FaceRig rig;                        ///< neutral, shapes, a reference 66-marker layout and head band
    std::shared_ptr<const Mesh> mesh;        ///< rig.neutral, shared by the bindings
    std::vector<char> face_area;             ///< #V: evaluated (skin of the face)
    std::vector<char> lips;                  ///< #V: within 8 mm of the lips' mid-vermilion lines (face area)
    std::vector<signed char> lip_side;       ///< #V: +1 upper lip, −1 lower, 0 neither (deform::lip_sides)
    std::vector<Eigen::Vector3d> upper, lower;  ///< mid-vermilion polylines, right corner to left (mm)
    Eigen::MatrixX3d normals;                ///< #V × 3 rest vertex normals
    std::vector<char> rigid;                 ///< #V: in a rigid part (eyes, teeth, …)
};

inline Subject make_subject(std::string name, sim::FaceRig rig, int face_vertices = 0) {
    Subject s;
    s.name = std::move(name);
    s.rig = std::move(rig);
    const Mesh& m = s.rig.neutral;
    const int nv = m.vertex_count();
    s.mesh = std::make_shared<const Mesh>(m);
    s.normals = vertex_normals(m.V, m.F);
    MarkerLayout skin;
    std::vector<int> verts;
    for (const MarkerInfo& k : s.rig.layout.markers())
        if (k.group != MarkerGroup::Jig && k.vertex) skin.add(k), verts.push_back(*k.vertex);
    Positions rest(static_cast<Eigen::Index>(verts.size()), 3);
    for (size_t k = 0; k < verts.size(); ++k) rest.row(static_cast<Eigen::Index>(k)) = m.V.row(verts[k]);
    s.rigid.assign(static_cast<size_t>(nv), 0);
    for (const auto& p : deform::find_rigid_parts(m, rest))
        for (int v : p.vertices) s.rigid[static_cast<size_t>(v)] = 1;
    s.lip_side = deform::lip_sides(m, skin, rest);
    // The lips' mid-vermilion lines: the reference lip markers on the vermilion (not the
    // philtrum's or the one below the lower lip, the "0" ones), by x.
    auto line = [&](MarkerGroup g) {
        std::vector<Eigen::Vector3d> p;
        for (int k = 0; k < skin.size(); ++k)
            if (skin[k].group == g && skin[k].name.find('0') == std::string::npos) p.push_back(rest.row(k).transpose());
        std::sort(p.begin(), p.end(), [](const auto& a, const auto& b) { return a.x() < b.x(); });
        return p;
    };
    s.upper = line(MarkerGroup::LipUpper);
    s.lower = line(MarkerGroup::LipLower);
    s.face_area.assign(static_cast<size_t>(nv), 0);
    s.lips.assign(static_cast<size_t>(nv), 0);
    for (int v = 0; v < nv; ++v) {
        if (s.rigid[static_cast<size_t>(v)]) continue;
        const Eigen::Vector3d x = m.V.row(v).transpose();
        if (face_vertices > 0) {
            s.face_area[static_cast<size_t>(v)] = v < face_vertices;
        } else {
            double d = 1e300;
            for (Eigen::Index k = 0; k < rest.rows(); ++k) d = std::min(d, (rest.row(k).transpose() - x).norm());
            s.face_area[static_cast<size_t>(v)] = d < 20;
        }
        if (!s.face_area[static_cast<size_t>(v)]) continue;
        double d = 1e300;
        for (const auto* l : {&s.upper, &s.lower})
            for (size_t k = 1; k < l->size(); ++k) {
                const Eigen::Vector3d a = (*l)[k - 1], b = (*l)[k];
                const double t = std::clamp((x - a).dot(b - a) / std::max(1e-12, (b - a).squaredNorm()), 0.0, 1.0);
                d = std::min(d, (a + t * (b - a) - x).norm());
            }
        s.lips[static_cast<size_t>(v)] = d < 8;
    }
    return s;
}

/// The ICT FaceKit (folder with generic_neutral_mesh.obj and the ARKit shapes): its face mask
/// (vertices 0..6705) is evaluated.
inline Subject ict_subject(const std::filesystem::path& dir) { return make_subject("ict", sim::load_rig(dir), 6706); }

/// The project's procedural rig: skin within 20 mm of its markers is evaluated.
inline Subject procedural_subject() { return make_subject("procedural", sim::procedural_rig()); }

/// What a random layout is made of.
struct LayoutSpec {
    std::uint32_t seed = 0;
    int markers = 60;         ///< skin markers in all, 40-80
    int per_lip = 8;          ///< markers on each lip's vermilion
    bool corners = true;      ///< a marker at each mouth corner
    bool jaw_line = true;     ///< markers along the jaw line
    bool head_band = true;    ///< the 7-marker head band (head space known)
    double off_skin_mm = 0;   ///< markers sit up to this far off the skin (uniform in [1, off_skin_mm])
};

/// `count` seeded specs covering 40-80 markers, 6-12 per lip, with and without corners, jaw
/// line, head band and markers off the skin.
inline std::vector<LayoutSpec> layout_specs(int count, std::uint32_t seed) {
    std::mt19937 rng(seed);
    std::vector<LayoutSpec> out;
    for (int k = 0; k < count; ++k) {
        LayoutSpec s;
        s.seed = static_cast<std::uint32_t>(rng());
        s.markers = std::uniform_int_distribution<int>(40, 80)(rng);
        s.per_lip = std::uniform_int_distribution<int>(6, 12)(rng);
        // Every combination of jaw line and head band, the rest at random.
        s.jaw_line = k % 2 == 0;
        s.head_band = (k / 2) % 2 == 0;
        s.corners = std::uniform_int_distribution<int>(0, 1)(rng) == 1;
        s.off_skin_mm = k % 3 == 0 ? 0.0 : 3.0;
        out.push_back(s);
    }
    return out;
}

/// One random layout on a subject, bound as `mofrag bind` binds one.
struct BenchLayout {
    LayoutSpec spec;
    std::shared_ptr<const deform::FaceBinding> binding;
    MarkerLayout source;            ///< the markers as a take names them: skin, then the head band
    std::vector<int> vertex;        ///< per skin marker: its mesh vertex
    std::vector<double> offset;     ///< per skin marker: distance off the skin along the normal, mm
    std::vector<std::vector<int>> ring;  ///< per skin marker: the mesh faces round its vertex
};

inline BenchLayout random_layout(const Subject& s, const LayoutSpec& spec) {
    BenchLayout L;
    L.spec = spec;
    std::mt19937 rng(spec.seed);
    std::uniform_real_distribution<double> u01(0, 1);
    const Mesh& m = *s.mesh;
    const int nv = m.vertex_count();
    std::vector<MarkerInfo> info;
    std::vector<char> used(static_cast<size_t>(nv), 0);
    auto nearest = [&](const Eigen::Vector3d& p, auto&& allowed) {
        int best = -1;
        double bd = 1e300;
        for (int v = 0; v < nv; ++v) {
            if (used[static_cast<size_t>(v)] || s.rigid[static_cast<size_t>(v)] || !allowed(v)) continue;
            const double d = (m.V.row(v).transpose() - p).squaredNorm();
            if (d < bd) bd = d, best = v;
        }
        return best;
    };
    auto add = [&](const std::string& name, MarkerGroup g, int v) {
        if (v < 0) return;
        used[static_cast<size_t>(v)] = 1;
        info.push_back({name, g, v});
        L.vertex.push_back(v);
    };
    auto point_on = [](const std::vector<Eigen::Vector3d>& l, double t) {
        std::vector<double> acc{0};
        for (size_t k = 1; k < l.size(); ++k) acc.push_back(acc.back() + (l[k] - l[k - 1]).norm());
        const double target = t * acc.back();
        for (size_t k = 1; k < l.size(); ++k)
            if (target <= acc[k] || k + 1 == l.size()) {
                const double a = (target - acc[k - 1]) / std::max(1e-12, acc[k] - acc[k - 1]);
                return Eigen::Vector3d((1 - a) * l[k - 1] + a * l[k]);
            }
        return l.back();
    };
    // Lips: per_lip markers spread along each lip's line with a little jitter, on that lip's
    // outer surface.
    for (int side : {1, -1}) {
        const auto& l = side > 0 ? s.upper : s.lower;
        for (int k = 0; k < spec.per_lip; ++k) {
            const double t = std::clamp((k + 0.5 + 0.6 * (u01(rng) - 0.5)) / spec.per_lip, 0.0, 1.0);
            const int v = nearest(point_on(l, t), [&](int w) {
                return s.lip_side[static_cast<size_t>(w)] == side && s.normals(w, 2) > 0.1;
            });
            std::string name = std::to_string(k);
            name.insert(0, side > 0 ? "up" : "lo");  // (GCC 12 warns falsely about "up" + std::string)
            add(name, side > 0 ? MarkerGroup::LipUpper : MarkerGroup::LipLower, v);
        }
    }
    if (spec.corners)
        for (int end : {0, 1}) {
            const Eigen::Vector3d a = end ? s.upper.back() : s.upper.front(), b = end ? s.lower.back() : s.lower.front();
            Eigen::Vector3d c = 0.5 * (a + b);
            c.x() += end ? 3.0 : -3.0;
            add(end ? "corner_l" : "corner_r", MarkerGroup::Other, nearest(c, [&](int w) { return s.normals(w, 2) > 0.2; }));
        }
    // The rest: a random, evenly spaced subset of skin near the reference layout's non-lip
    // markers (forehead, brows, nose, cheeks, nasolabial folds, chin, and the jaw line if
    // wanted), each in the group of the reference marker it is nearest.
    std::vector<Eigen::Vector3d> ref;
    std::vector<MarkerGroup> ref_group;
    for (const MarkerInfo& k : s.rig.layout.markers()) {
        if (!k.vertex || k.group == MarkerGroup::Jig || k.group == MarkerGroup::LipUpper || k.group == MarkerGroup::LipLower)
            continue;
        if (!spec.jaw_line && k.group == MarkerGroup::Jaw) continue;
        ref.push_back(m.V.row(*k.vertex).transpose());
        ref_group.push_back(k.group);
    }
    std::vector<int> cand;
    std::vector<MarkerGroup> cand_group;
    for (int v = 0; v < nv; ++v) {
        if (s.rigid[static_cast<size_t>(v)] || !s.face_area[static_cast<size_t>(v)] || used[static_cast<size_t>(v)]) continue;
        if (s.normals(v, 2) < 0.3 || s.lip_side[static_cast<size_t>(v)] != 0) continue;
        const Eigen::Vector3d x = m.V.row(v).transpose();
        double best = 81;
        int g = -1;
        for (size_t r = 0; r < ref.size(); ++r)
            if ((ref[r] - x).squaredNorm() < best) best = (ref[r] - x).squaredNorm(), g = static_cast<int>(r);
        if (g < 0) continue;
        bool near_lip = false;
        for (int w : L.vertex) near_lip |= (m.V.row(w).transpose() - x).norm() < 7;
        if (near_lip) continue;
        cand.push_back(v);
        cand_group.push_back(ref_group[static_cast<size_t>(g)]);
    }
    std::vector<size_t> order(cand.size());
    for (size_t k = 0; k < order.size(); ++k) order[k] = k;
    std::shuffle(order.begin(), order.end(), rng);
    const int want = std::max(0, spec.markers - static_cast<int>(info.size()));
    std::vector<size_t> picked;
    for (double spacing = 30; spacing > 2; spacing *= 0.93) {
        picked.clear();
        for (size_t o : order) {
            if (static_cast<int>(picked.size()) == want) break;
            const Eigen::Vector3d x = m.V.row(cand[o]).transpose();
            bool ok = true;
            for (size_t p : picked) ok = ok && (m.V.row(cand[p]).transpose() - x).norm() >= spacing;
            if (ok) picked.push_back(o);
        }
        if (static_cast<int>(picked.size()) == want) break;
    }
    for (size_t k = 0; k < picked.size(); ++k) {
        std::string name = std::to_string(k);
        name.insert(name.begin(), 'm');
        add(name, cand_group[picked[k]], cand[picked[k]]);
    }
    // Off the skin: each marker's distance along the vertex normal.
    for (size_t k = 0; k < L.vertex.size(); ++k)
        L.offset.push_back(spec.off_skin_mm > 0 ? 1 + (spec.off_skin_mm - 1) * u01(rng) : 0.0);
    std::vector<std::vector<int>> faces_of(static_cast<size_t>(nv));
    for (Eigen::Index f = 0; f < m.F.rows(); ++f)
        for (int c = 0; c < 3; ++c) faces_of[static_cast<size_t>(m.F(f, c))].push_back(static_cast<int>(f));
    for (int v : L.vertex) L.ring.push_back(faces_of[static_cast<size_t>(v)]);
    // The binding, as bind writes it and face_binding reads it back.
    std::vector<MarkerInfo> src = info;
    Positions jig_rest(0, 3);
    if (spec.head_band) {
        jig_rest = s.rig.jig_rest;
        for (int k = 0; k < jig_rest.rows(); ++k) src.push_back({sim::jig_name(k), MarkerGroup::Jig, std::nullopt});
    }
    L.source = MarkerLayout(src);
    deform::FaceBinding b = deform::bind_layout(s.mesh, L.source, jig_rest, s.name);
    Positions head(b.rest.rows(), 3);
    for (Eigen::Index k = 0; k < head.rows(); ++k)
        head.row(k) = b.rest.row(k) + L.offset[static_cast<size_t>(k)] * s.normals.row(L.vertex[static_cast<size_t>(k)]);
    b.warp = std::make_shared<const deform::RetargetWarp>(head, b.rest);
    L.binding = std::make_shared<const deform::FaceBinding>(std::move(b));
    return L;
}

/// A take: per frame, the rig's shape weights (rig order).
using WeightSequence = std::vector<Eigen::VectorXd>;

/// Ramps into and out of each ARKit expression (ramp_frames each, from and back to neutral)
/// and then speech_frames of speech at 60 Hz: the jaw opening and closing a few times a second
/// with lip shapes (pucker, funnel, smile, roll, upper up, lower down, close, press) blended in
/// and out at their own rates. Shapes the rig lacks are left out.
inline WeightSequence expression_sequence(const sim::FaceRig& rig, int ramp_frames, int speech_frames,
                                          std::uint32_t seed = 7) {
    using W = std::vector<std::pair<std::string, double>>;
    const std::vector<W> expressions = {
        {{"jawOpen", 0.7}},
        {{"jawOpen", 1.0}},
        {{"mouthSmile_L", 0.8}, {"mouthSmile_R", 0.8}},
        {{"mouthPucker", 0.9}},
        {{"mouthFunnel", 0.8}, {"jawOpen", 0.2}},
        {{"mouthLeft", 0.7}},
        {{"mouthRollLower", 0.6}, {"mouthRollUpper", 0.4}},
        {{"mouthStretch_L", 0.6}, {"mouthStretch_R", 0.6}, {"jawOpen", 0.3}},
        {{"mouthFrown_L", 0.8}, {"mouthFrown_R", 0.8}},
        {{"mouthUpperUp_L", 0.7}, {"mouthUpperUp_R", 0.7}, {"mouthLowerDown_L", 0.7}, {"mouthLowerDown_R", 0.7}},
        {{"cheekPuff", 0.8}, {"cheekPuff_L", 0.8}, {"cheekPuff_R", 0.8}},
        {{"cheekSquint_L", 0.8}, {"cheekSquint_R", 0.8}, {"mouthSmile_L", 0.5}, {"mouthSmile_R", 0.5}},
        {{"browInnerUp", 0.9}, {"browInnerUp_L", 0.9}, {"browInnerUp_R", 0.9}, {"browOuterUp_L", 0.6}, {"browOuterUp_R", 0.6}},
        {{"browDown_L", 0.8}, {"browDown_R", 0.8}, {"noseSneer_L", 0.5}, {"noseSneer_R", 0.5}},
        {{"jawLeft", 0.6}, {"mouthPress_L", 0.5}, {"mouthPress_R", 0.5}},
        {{"jawForward", 0.5}, {"mouthShrugLower", 0.6}},
        {{"jawOpen", 0.5}, {"mouthClose", 0.3}},
        {{"jawOpen", 0.6}, {"mouthLowerDown_L", 0.5}, {"mouthLowerDown_R", 0.5}, {"mouthFunnel", 0.3}},
        {{"jawOpen", 0.4}, {"mouthSmile_L", 0.6}, {"mouthSmile_R", 0.6}, {"mouthUpperUp_L", 0.4}, {"mouthUpperUp_R", 0.4}},
    };
    auto index = [&](const std::string& n) { return rig.shape_index(n); };
    WeightSequence out;
    const Eigen::VectorXd zero = Eigen::VectorXd::Zero(rig.shape_count());
    for (const W& e : expressions)
        for (int f = 0; f < ramp_frames; ++f) {
            const double a = std::sin(M_PI * (f + 1) / (ramp_frames + 1));
            Eigen::VectorXd w = zero;
            for (const auto& [n, x] : e)
                if (auto i = index(n)) w[*i] = a * x;
            out.push_back(w);
        }
    const std::vector<std::pair<std::string, double>> speech = {
        {"jawOpen", 0.5},        {"mouthPucker", 0.6},     {"mouthFunnel", 0.5},      {"mouthSmile_L", 0.5},
        {"mouthSmile_R", 0.5},   {"mouthRollLower", 0.5},  {"mouthUpperUp_L", 0.5},   {"mouthUpperUp_R", 0.5},
        {"mouthLowerDown_L", 0.5}, {"mouthLowerDown_R", 0.5}, {"mouthClose", 0.3},   {"mouthPress_L", 0.4},
        {"mouthPress_R", 0.4}};
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> freq(0.8, 3.0), phase(0, 2 * M_PI);
    std::vector<std::array<double, 2>> fp;
    for (size_t k = 0; k < speech.size(); ++k) fp.push_back({freq(rng), phase(rng)});
    for (int f = 0; f < speech_frames; ++f) {
        const double t = f / 60.0, env = deform::smoothstep(0, 0.25, t) * (1 - deform::smoothstep((speech_frames - 15) / 60.0, (speech_frames - 1) / 60.0, t));
        Eigen::VectorXd w = zero;
        for (size_t k = 0; k < speech.size(); ++k)
            if (auto i = index(speech[k].first))
                w[*i] = env * speech[k].second * std::max(0.0, std::sin(2 * M_PI * fp[k][0] * t + fp[k][1]));
        out.push_back(w);
    }
    return out;
}

/// Accuracy and smoothness of one layout and method over a take.
struct LayoutResult {
    double face_mean_mm = 0, lip_mean_mm = 0, p99_mm = 0, max_mm = 0;
    int vertices_over_5mm = 0;     ///< face-area vertices more than 5 mm off at some frame
    int pop_frames = 0;            ///< frames with a vertex moving > 3 × the largest marker step + 1 mm
    double worst_excess_mm = 0;    ///< largest vertex step − (3 × marker step + 1 mm) over the take
    double worst_jump_mm = 0;      ///< the vertex step of that frame
    double setup_s = 0, ms_per_frame = 0;
    int frames = 0;
    int worst_vertex = -1, worst_frame = -1;  ///< where the largest error is
};

/// Drives `layout`'s binding through live::Face with the markers of each frame of `take` (in
/// head space = mesh space: each marker on its vertex of the true mesh, off the skin along the
/// true normal; the head band at rest) and compares the mesh with the true one.
/// `on_frame` (optional) sees the face after each frame with the true mesh and the frame's index.
inline LayoutResult evaluate(const Subject& s, const BenchLayout& L, deform::Method method,
                             const deform::DeformOptions& options, const WeightSequence& take,
                             const std::function<void(const live::Face&, const Eigen::MatrixX3d&, int)>& on_frame = {}) {
    LayoutResult r;
    const auto t0 = std::chrono::steady_clock::now();
    live::Face face(L.binding, L.source, method, options);
    r.setup_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const Mesh& m = *s.mesh;
    const int nv = m.vertex_count();
    const int nm = static_cast<int>(L.vertex.size());
    const deform::FaceBinding& b = *L.binding;
    MarkerFrame f(L.source.size());
    for (int k = 0; k < b.jig_rest.rows(); ++k) f.set(nm + k, Eigen::Vector3d(b.jig_rest.row(k).transpose()));
    Eigen::MatrixX3d truth(nv, 3), prev_V;
    Positions prev_P;
    std::vector<double> worst(static_cast<size_t>(nv), 0);
    constexpr double bin = 0.01;
    std::vector<std::int64_t> hist(5001, 0);
    double sum_face = 0, sum_lip = 0;
    std::int64_t n_face = 0, n_lip = 0;
    double deform_s = 0;
    for (const Eigen::VectorXd& w : take) {
        truth = m.V;
        for (int i = 0; i < w.size(); ++i)
            if (w[i] != 0) truth += w[i] * s.rig.shape_deltas[static_cast<size_t>(i)];
        Positions P(nm, 3);
        for (int k = 0; k < nm; ++k) {
            Eigen::Vector3d n = Eigen::Vector3d::Zero();
            for (int t : L.ring[static_cast<size_t>(k)]) {
                const Eigen::Vector3d a = truth.row(m.F(t, 0)), bb = truth.row(m.F(t, 1)), c = truth.row(m.F(t, 2));
                n += (bb - a).cross(c - a);
            }
            const Eigen::Vector3d x = truth.row(L.vertex[static_cast<size_t>(k)]).transpose() + L.offset[static_cast<size_t>(k)] * n.normalized();
            P.row(k) = x.transpose();
            f.set(k, x);
        }
        const auto a = std::chrono::steady_clock::now();
        face.drive(f);
        deform_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - a).count();
        const Eigen::MatrixX3d& V = face.vertices();
        if (on_frame) on_frame(face, truth, r.frames);
        for (int v = 0; v < nv; ++v) {
            if (!s.face_area[static_cast<size_t>(v)]) continue;
            const double e = (V.row(v) - truth.row(v)).norm();
            sum_face += e, ++n_face;
            if (s.lips[static_cast<size_t>(v)]) sum_lip += e, ++n_lip;
            worst[static_cast<size_t>(v)] = std::max(worst[static_cast<size_t>(v)], e);
            if (e > r.max_mm) r.max_mm = e, r.worst_vertex = v, r.worst_frame = r.frames;
            ++hist[std::min<size_t>(hist.size() - 1, static_cast<size_t>(e / bin))];
        }
        if (prev_V.rows() == nv) {
            const double marker_step = (P - prev_P).rowwise().norm().maxCoeff();
            const double jump = (V - prev_V).rowwise().norm().maxCoeff();
            const double excess = jump - (3 * marker_step + 1);
            if (excess > 0) ++r.pop_frames;
            if (excess > r.worst_excess_mm) r.worst_excess_mm = excess, r.worst_jump_mm = jump;
        }
        prev_V = V;
        prev_P = P;
        ++r.frames;
    }
    r.face_mean_mm = sum_face / static_cast<double>(std::max<std::int64_t>(1, n_face));
    r.lip_mean_mm = sum_lip / static_cast<double>(std::max<std::int64_t>(1, n_lip));
    std::int64_t acc = 0;
    for (size_t k = 0; k < hist.size(); ++k) {
        acc += hist[k];
        if (acc >= 0.99 * static_cast<double>(n_face)) {
            r.p99_mm = (static_cast<double>(k) + 1) * bin;
            break;
        }
    }
    for (int v = 0; v < nv; ++v) {
        r.vertices_over_5mm += worst[static_cast<size_t>(v)] > 5;
    }
    r.ms_per_frame = 1000 * deform_s / std::max(1, r.frames);
    return r;
}

/// Pops of a real take driven through the live path.
struct TakePops {
    int frames = 0;
    int over = 0;                    ///< frames with a vertex moving > 3 × the largest marker step + 1 mm
    int worst_frame = -1, worst_vertex = -1;
    double worst_jump_mm = 0;        ///< that vertex's step in the frame of the largest excess
    double worst_step_mm = 0;        ///< the largest marker step of that frame
    double ms_per_frame = 0;         ///< the face stage, mean
    struct Pop {
        int frame, vertex;
        double jump_mm, step_mm;
    };
    std::vector<Pop> pops;           ///< every frame over the limit
};

/// Every frame of `take` through the engine as `mofrag deform --binding` sets it up (raw
/// markers stabilised on the jig, no filter). The markers' step is taken as the face sees
/// them: the binding's skin markers in head space (held where they have no position), warped
/// onto the mesh; the vertices' in mesh space (= head space).
inline TakePops take_pops(std::shared_ptr<const deform::FaceBinding> face, const Take& take, deform::Method method,
                          const deform::DeformOptions& options) {
    live::EngineOptions o = live::clean_input_options();
    o.pipeline.stabilize = true;
    o.pipeline.auto_stable_count = 0;
    o.method = method;
    o.deform = options;
    live::Engine engine(take.layout, take.rate_hz, o, face);
    const int nm = face->face.size();
    std::vector<int> rows;
    for (int k = 0; k < nm; ++k) rows.push_back(take.layout.index_of(face->face[k].name).value_or(-1));
    Positions held = face->rest, warped, prev_warped;
    Eigen::MatrixX3d prev_V;
    TakePops r;
    double worst_excess = 0, face_s = 0;
    for (const MarkerFrame& in : take.frames) {
        const live::EngineFrame& f = engine.process(in);
        if (!f.V) break;
        face_s += f.times.face_s;
        const MarkerFrame& h = f.pipeline->stabilized;
        for (int k = 0; k < nm; ++k) {
            const int row = rows[static_cast<size_t>(k)];
            if (row >= 0 && h.valid(row) && h.P.row(row).allFinite()) held.row(k) = h.P.row(row);
        }
        if (face->warp) face->warp->apply(held, warped);
        else warped = held;
        if (prev_V.rows() == f.V->rows()) {
            const double step = (warped - prev_warped).rowwise().norm().maxCoeff();
            Eigen::Index v = 0;
            const double jump = (*f.V - prev_V).rowwise().norm().maxCoeff(&v);
            const double excess = jump - (3 * step + 1);
            if (excess > 0) ++r.over, r.pops.push_back({r.frames, static_cast<int>(v), jump, step});
            if (excess > worst_excess) {
                worst_excess = excess;
                r.worst_jump_mm = jump;
                r.worst_step_mm = step;
                r.worst_frame = r.frames;
                r.worst_vertex = static_cast<int>(v);
            }
        }
        prev_V = *f.V;
        prev_warped = warped;
        ++r.frames;
    }
    r.ms_per_frame = 1000 * face_s / std::max(1, r.frames);
    return r;
}

}  // namespace mofrag::bench
