#include <Eigen/Dense>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <numeric>

#include "bind/detail/stages.h"
#include "core/error.h"
#include "geometry/components.h"

namespace mofrag::bind::detail {

Similarity umeyama_fit(const Positions& from, const Positions& to, const std::vector<double>& w, bool scale) {
    // Weighted similarity (Umeyama), weights ≥ 0.
    double ws = 0;
    Eigen::Vector3d mf = Eigen::Vector3d::Zero(), mt = Eigen::Vector3d::Zero();
    for (Eigen::Index i = 0; i < from.rows(); ++i) {
        ws += w[static_cast<size_t>(i)];
        mf += w[static_cast<size_t>(i)] * from.row(i).transpose();
        mt += w[static_cast<size_t>(i)] * to.row(i).transpose();
    }
    Similarity s;
    if (!(ws > 0)) return s;
    mf /= ws;
    mt /= ws;
    Eigen::Matrix3d C = Eigen::Matrix3d::Zero();
    double var = 0;
    for (Eigen::Index i = 0; i < from.rows(); ++i) {
        const Eigen::Vector3d a = from.row(i).transpose() - mf, b = to.row(i).transpose() - mt;
        C += w[static_cast<size_t>(i)] * b * a.transpose();
        var += w[static_cast<size_t>(i)] * a.squaredNorm();
    }
    Eigen::JacobiSVD<Eigen::Matrix3d> svd(C, Eigen::ComputeFullU | Eigen::ComputeFullV);
    Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
    if ((svd.matrixU() * svd.matrixV().transpose()).determinant() < 0) D(2, 2) = -1;
    s.R = svd.matrixU() * D * svd.matrixV().transpose();
    s.scale = scale && var > 0 ? (svd.singularValues().asDiagonal() * D).trace() / var : 1.0;
    s.t = mt - s.scale * s.R * mf;
    return s;
}

// Point-to-surface ICP with scale from `T0`; scale stays within [lo, hi].
Fit icp(const Positions& X, const SurfaceIndex& surface, Similarity T, int iterations, double lo, double hi,
        double keep_fraction) {
    const Eigen::Index n = X.rows();
    Positions Y(n, 3), Q(n, 3);
    std::vector<double> d(static_cast<size_t>(n)), w(static_cast<size_t>(n));
    Fit fit;
    for (int it = 0; it <= iterations; ++it) {
        for (Eigen::Index i = 0; i < n; ++i) {
            const Eigen::Vector3d y = T.apply(X.row(i).transpose());
            const SurfaceIndex::Hit h = surface.closest(y);
            Q.row(i) = h.point.transpose();
            d[static_cast<size_t>(i)] = h.distance;
        }
        // Trimmed: the worst 15 % (a marker off the skin, a mislabelled one) do not pull.
        std::vector<double> sorted = d;
        std::sort(sorted.begin(), sorted.end());
        const size_t keep = std::max<size_t>(4, static_cast<size_t>(keep_fraction * static_cast<double>(n)));
        const double cut = sorted[std::min(keep, sorted.size()) - 1];
        double ss = 0;
        for (size_t k = 0; k < std::min(keep, sorted.size()); ++k) ss += sorted[k] * sorted[k];
        const double score = std::sqrt(ss / static_cast<double>(std::min(keep, sorted.size())));
        if (score < fit.score) {
            fit.score = score;
            fit.T = T;
        }
        if (it == iterations) break;
        for (size_t k = 0; k < w.size(); ++k) w[k] = d[k] <= cut ? 1.0 : 0.0;
        Similarity S = umeyama_fit(X, Q, w, true);
        if (S.scale < lo || S.scale > hi) {
            // Keep the scale in range: refit the rotation with the clamped scale.
            const double s = std::clamp(S.scale, lo, hi);
            Similarity R = umeyama_fit(X * s, Q, w, false);
            S.R = R.R;
            S.scale = s;
            S.t = R.t;
        }
        T = S;
    }
    return fit;
}


namespace {

// The markers' own frame: depth = least principal axis, lateral = their symmetry plane's
// normal (searched in the plane across the depth), up = depth × lateral; each of its
// orientations on the mesh's axes placed on the mesh's outside, three ways across.
std::vector<Similarity> pose_guesses(const Positions& X, const Eigen::Vector3d& cx, const Eigen::MatrixX3d& V,
                                     const Eigen::Vector3d& centre, int lr_axis) {
    std::vector<Similarity> starts;
    const Positions Xc = X.rowwise() - cx.transpose();
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> pca(Xc.transpose() * Xc);
    const Eigen::Vector3d e1 = pca.eigenvectors().col(2), e2 = pca.eigenvectors().col(1);
    const Eigen::Vector3d depth = pca.eigenvectors().col(0);
    Eigen::Vector3d lat = e1;
    double ls = INFINITY;
    for (int k = 0; k < 180; k += 2) {
        const double th = k * M_PI / 180;
        const Eigen::Vector3d n = std::cos(th) * e1 + std::sin(th) * e2;
        const double s = mirror_score(X, cx, n);
        if (s < ls) {
            ls = s;
            lat = n;
        }
    }
    const Eigen::Vector3d up = depth.cross(lat).normalized();
    Eigen::Matrix3d A;
    A << lat, up, depth;
    const int p = (lr_axis + 1) % 3, q = (lr_axis + 2) % 3;
    for (int swap = 0; swap < 2; ++swap) {
        const Eigen::Vector3d mu = Eigen::Vector3d::Unit(swap ? q : p);
        Eigen::Matrix3d B;
        B << Eigen::Vector3d::Unit(lr_axis), mu, Eigen::Vector3d::Unit(lr_axis).cross(mu);
        for (const auto& sg : {Eigen::Vector3d(1, 1, 1), Eigen::Vector3d(1, -1, -1), Eigen::Vector3d(-1, 1, -1),
                               Eigen::Vector3d(-1, -1, 1)}) {
            const Eigen::Matrix3d R = B * sg.asDiagonal() * A.transpose();
            // Place the rotated shell on the mesh's outside along its depth direction,
            // centred on the symmetry plane and on the part of the mesh near that side.
            const Eigen::Vector3d dd = R * depth;
            const Positions Y = (R * Xc.transpose()).transpose();
            const double ymax = (Y * dd).maxCoeff();
            const Eigen::VectorXd vd = V * dd;
            const double vmax = vd.maxCoeff();
            const Eigen::Vector3d w = dd.cross(Eigen::Vector3d::Unit(lr_axis)).normalized();
            double wsum = 0;
            int wn = 0;
            for (Eigen::Index i = 0; i < V.rows(); ++i)
                if (vd(i) > vmax - 60) {
                    wsum += V.row(i).dot(w);
                    ++wn;
                }
            const double wc = wn ? wsum / wn : centre.dot(w);
            for (double off : {-25.0, 0.0, 25.0}) {
                Similarity S;
                S.R = R;
                // T(x) = R (x − cx) + placed: the centroid lands at `placed`.
                const Eigen::Vector3d placed = centre - centre.dot(dd) * dd - centre.dot(w) * w +
                                               (vmax - ymax) * dd + (wc + off) * w;
                S.t = placed - R * cx;
                starts.push_back(S);
            }
        }
    }
    return starts;
}

// The similarity that maps the --landmarks markers of nf onto their vertices.
Similarity landmark_guess(const Mesh& mesh_mm, const std::filesystem::path& mesh_path, const Take& take,
                          const std::string& take_name, const BindOptions& o, const std::vector<char>& used,
                          const MarkerFrame& nf) {
    std::vector<int> rows, verts;
    for (const auto& [name, v] : o.landmarks) {
        const auto row = take.layout.index_of(name);
        if (!row) throw FormatError(take_name, "landmark marker " + name + " is not in the take");
        if (!used[static_cast<size_t>(*row)])
            throw FormatError(take_name, "landmark marker " + name + " is seen in fewer than half of the frames");
        if (v >= mesh_mm.vertex_count())
            throw FormatError(mesh_path, "landmark vertex " + std::to_string(v) + " (" + name + ") is outside the mesh");
        rows.push_back(*row);
        verts.push_back(v);
    }
    if (rows.size() < 3) throw UsageError("--landmarks needs at least 3 marker → vertex pairs");
    Positions A = rows_of(nf, rows), B(static_cast<Eigen::Index>(rows.size()), 3);
    for (size_t k = 0; k < verts.size(); ++k) B.row(static_cast<Eigen::Index>(k)) = mesh_mm.V.row(verts[k]);
    return umeyama_fit(A, B, std::vector<double>(rows.size(), 1.0), true);
}

// The best of the ICP fits from every start: rigid first (a free scale lets a wrong pose
// shrink onto a patch), then the few best rigid poses each refined with scale (a human face
// in mm on a human face in mm, within a third); the best of those wins (a wrong pose can
// beat the right one at the wrong scale). r.second_score_mm: the best distinct pose's score.
Fit best_fit(const Positions& X, const SurfaceIndex& whole, const std::vector<Similarity>& starts, double keep,
             BindResult& r) {
    std::vector<Fit> fits(starts.size());
#pragma omp parallel for schedule(dynamic)
    for (int k = 0; k < static_cast<int>(starts.size()); ++k)
        fits[static_cast<size_t>(k)] = icp(X, whole, starts[static_cast<size_t>(k)], 40, 1.0, 1.0, keep);
    std::vector<size_t> order(fits.size());
    std::iota(order.begin(), order.end(), 0);
    std::sort(order.begin(), order.end(), [&](size_t a, size_t c) { return fits[a].score < fits[c].score; });
    Fit best = fits[order[0]];
    if (order.size() > 1) r.second_score_mm = INFINITY;
    for (size_t k = 1; k < order.size(); ++k) {
        // The next fit that is a different pose (rotation more than 20° away).
        const Eigen::AngleAxisd d(fits[order[k]].T.R * best.T.R.transpose());
        if (std::abs(d.angle()) > 20 * M_PI / 180) {
            r.second_score_mm = fits[order[k]].score;
            break;
        }
    }
    const size_t top = std::min<size_t>(order.size(), 6);
    std::vector<Fit> refined(top);
#pragma omp parallel for schedule(dynamic)
    for (int k = 0; k < static_cast<int>(top); ++k)
        refined[static_cast<size_t>(k)] = icp(X, whole, fits[order[static_cast<size_t>(k)]].T, 40, 0.75, 1.33, keep);
    size_t w = 0;
    for (size_t k = 1; k < top; ++k)
        if (refined[k].score < refined[w].score) w = k;
    best = refined[w];
    if (top > 1) {
        r.second_score_mm = INFINITY;
        for (size_t k = 0; k < top; ++k) {
            const Eigen::AngleAxisd d(refined[k].T.R * best.T.R.transpose());
            if (k != w && std::abs(d.angle()) > 20 * M_PI / 180)
                r.second_score_mm = std::min(r.second_score_mm, refined[k].score);
        }
    }
    return best;
}

// The mesh component most of X's markers land on under T.
int skin_component(const Positions& X, const SurfaceIndex& whole, const Similarity& T, const std::vector<int>& comp,
                   int ncomp) {
    std::vector<int> votes(static_cast<size_t>(std::max(1, ncomp)), 0);
    for (Eigen::Index i = 0; i < X.rows(); ++i) {
        const SurfaceIndex::Hit h = whole.closest(T.apply(X.row(i).transpose()));
        ++votes[static_cast<size_t>(comp[static_cast<size_t>(h.face)])];
    }
    return static_cast<int>(std::max_element(votes.begin(), votes.end()) - votes.begin());
}

// The rigid cluster's markers sorted by the fit: on the skin (still face markers) or off it
// (the head band).
struct BandSplit {
    std::vector<int> off_skin, on_skin;
    double nearest_off = INFINITY;  // mm
};

BandSplit split_band(const std::vector<int>& cluster, const std::vector<int>& band_seed, const MarkerFrame& nf,
                     const SurfaceIndex& surface, const Similarity& T) {
    BandSplit s;
    for (int j : cluster) {
        const SurfaceIndex::Hit h = surface.closest(T.apply(nf.P.row(j).transpose()));
        const bool seed = std::find(band_seed.begin(), band_seed.end(), j) != band_seed.end();
        (h.distance < 4 && !seed ? s.on_skin : s.off_skin).push_back(j);  // the most rigid set stays
        if (h.distance >= 4) s.nearest_off = std::min(s.nearest_off, h.distance);
    }
    return s;
}

// A weak band is told from the face by the fit only when it is clearly off the skin: nearer
// than twice the face markers' own distance (90th percentile) it may be face markers of a
// face unlike the mesh. False with the reason in *note otherwise.
bool weak_band_splits(const BandSplit& s, const std::vector<int>& non_cluster, const MarkerFrame& nf,
                      const SurfaceIndex& surface, const Similarity& T, std::string* note) {
    std::vector<double> dface;
    for (int j : non_cluster) dface.push_back(surface.closest(T.apply(nf.P.row(j).transpose())).distance);
    std::sort(dface.begin(), dface.end());
    const double p90 = dface.empty() ? 0 : dface[static_cast<size_t>(0.9 * static_cast<double>(dface.size() - 1))];
    *note = fmt("; %.0f rigid markers off the skin, the nearest %.1f mm from it", static_cast<double>(s.off_skin.size()),
                std::isfinite(s.nearest_off) ? s.nearest_off : 0.0) +
            fmt(" (face markers: 90 %% within %.1f mm)", p90);
    return s.off_skin.size() >= 3 && s.nearest_off >= 2 * p90;
}

}  // namespace

FitOutcome fit_to_mesh(const Mesh& mesh_mm, const std::filesystem::path& mesh_path, int lr_axis, const Take& take,
                       const std::string& take_name, const BindOptions& o, const MarkerFrame& nf, std::int64_t neutral,
                       MarkerSets& ms, BindResult& r, const std::function<void(const std::string&)>& say) {
    const Eigen::MatrixX3d& V = mesh_mm.V;
    const Eigen::Vector3d centre = box_centre(V);
    // Surface: the mesh's components; the fit starts on the largest and ends on the one the
    // markers land on.
    int ncomp = 0;
    const std::vector<int> comp = geometry::face_components(mesh_mm.vertex_count(), mesh_mm.F, &ncomp);
    const SurfaceIndex whole(V, mesh_mm.F);

    // The fit, twice: first every marker (the head band off the skin is trimmed away as
    // outliers), which tells the rigid cluster's markers on the skin (a nose bridge, a
    // forehead that did not move: still face markers) from the head band off it; then the
    // face markers alone.
    FitOutcome out;
    Fit& best = out.best;
    const std::vector<int> cluster = ms.jig;
    bool weak_split_ok = true;
    std::string weak_split_note;
    const std::vector<int> non_cluster = ms.face_rows;
    for (int pass = ms.jig.empty() || ms.named ? 1 : 0; pass < 5; ++pass) {
        const double keep = pass == 0 ? 0.75 : 0.85;
        if (pass >= 2) say("bind: settling the head band");
        const Positions X = rows_of(nf, pass == 0 ? ms.seen_rows : ms.face_rows);

        // Initial guesses.
        out.cx = X.colwise().mean().transpose();
        std::vector<Similarity> starts;
        if (pass >= 2 || (pass == 1 && !o.landmarks.empty() && std::isfinite(best.score)))
            starts.push_back(best.T);  // settling the jig: refine the pose found
        else if (!o.landmarks.empty())
            starts.push_back(landmark_guess(mesh_mm, mesh_path, take, take_name, o, ms.used, nf));
        else
            starts = pose_guesses(X, out.cx, V, centre, lr_axis);
        if (pass == 1 && std::isfinite(best.score)) starts.push_back(best.T);  // the all-markers pose
        r.starts = std::max(r.starts, static_cast<int>(starts.size()));
        say("bind: fitting " + std::to_string(X.rows()) + (pass == 0 ? " markers" : " face markers") + " of frame " +
            std::to_string(neutral) + " to the mesh (" + std::to_string(starts.size()) + " initial guesses)");
        best = best_fit(X, whole, starts, keep, r);

        // Refine on the component most markers land on.
        const int skin = skin_component(X, whole, best.T, comp, ncomp);
        std::vector<int> fs;
        for (size_t f = 0; f < comp.size(); ++f)
            if (comp[f] == skin) fs.push_back(static_cast<int>(f));
        out.surface = std::make_unique<SurfaceIndex>(V, mesh_mm.F, fs);
        say("bind: refining on mesh component " + std::to_string(skin) + " of " + std::to_string(ncomp));
        best = icp(X, *out.surface, best.T, 60, 0.75, 1.33, keep);
        if (cluster.empty() || ms.named) break;  // a band the user named is kept as named
        BandSplit s = split_band(cluster, ms.band_seed, nf, *out.surface, best.T);
        if (ms.weak_band)  // judged on the last pass
            weak_split_ok = weak_band_splits(s, non_cluster, nf, *out.surface, best.T, &weak_split_note);
        if (s.off_skin.size() < 3) {  // no band off the skin: the whole cluster is the jig
            s.off_skin = cluster;
            s.on_skin.clear();
        }
        std::vector<int> rows = non_cluster;
        rows.insert(rows.end(), s.on_skin.begin(), s.on_skin.end());
        std::sort(rows.begin(), rows.end());
        if (pass > 0 && rows == ms.face_rows) break;  // settled
        ms.face_rows = rows;
        ms.jig = s.off_skin;
        r.jig_note = std::to_string(ms.jig.size()) + " rigid head markers off the skin" +
                     fmt(" (rigidity confidence %.2f", r.band_confidence) +
                     (ms.weak_band ? ", weak: told from the still face markers by the fit):" : "):");
        for (int j : ms.jig) r.jig_note += " " + take.layout[j].name;
        if (!s.on_skin.empty()) r.jig_note += "; " + std::to_string(s.on_skin.size()) + " more rigid with them on the skin";
    }
    if (ms.weak_band && !weak_split_ok) refuse_band(take_name, ms.band_detail + weak_split_note, o.band_margin);
    return out;
}

}  // namespace mofrag::bind::detail
