#include "bind/bind.h"

#include <Eigen/Dense>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <memory>
#include <numeric>

#include "bind/surface.h"
#include "core/error.h"
#include "core/rigid_alignment.h"

namespace mofrag::bind {

namespace {

std::string fmt(const char* f, double a, double b = 0, double c = 0) {
    char buf[256];
    std::snprintf(buf, sizeof buf, f, a, b, c);
    return buf;
}

double median(std::vector<double> v) {
    if (v.empty()) return 0;
    const auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
    std::nth_element(v.begin(), mid, v.end());
    return *mid;
}

// Rows of `take` frame k, in `rows` order, as #rows × 3.
Positions rows_of(const MarkerFrame& f, const std::vector<int>& rows) {
    Positions P(static_cast<Eigen::Index>(rows.size()), 3);
    for (size_t i = 0; i < rows.size(); ++i) P.row(static_cast<Eigen::Index>(i)) = f.P.row(rows[i]);
    return P;
}

bool all_valid(const MarkerFrame& f, const std::vector<int>& rows) {
    for (int r : rows)
        if (!f.valid(r) || !f.P.row(r).allFinite()) return false;
    return true;
}

// Frames spread evenly over the take, at most `n`.
std::vector<size_t> sample_frames(size_t count, size_t n) {
    std::vector<size_t> out;
    const size_t step = std::max<size_t>(1, count / std::max<size_t>(1, n));
    for (size_t k = 0; k < count; k += step) out.push_back(k);
    return out;
}

// Mean distance from each mirrored point to its nearest original point: 0 for a cloud
// symmetric about the plane through c with unit normal n.
double mirror_score(const Positions& P, const Eigen::Vector3d& c, const Eigen::Vector3d& n) {
    double sum = 0;
    for (Eigen::Index i = 0; i < P.rows(); ++i) {
        const Eigen::Vector3d p = P.row(i).transpose();
        const Eigen::Vector3d m = p - 2 * (p - c).dot(n) * n;
        sum += std::sqrt((P.rowwise() - m.transpose()).rowwise().squaredNorm().minCoeff());
    }
    return sum / static_cast<double>(std::max<Eigen::Index>(1, P.rows()));
}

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

struct Fit {
    Similarity T;
    double score = INFINITY;  // trimmed RMS distance to the surface, mm
};

// Point-to-surface ICP with scale from `T0`; scale stays within [lo, hi].
Fit icp(const Positions& X, const SurfaceIndex& surface, Similarity T, int iterations, double lo, double hi,
        double keep_fraction = 0.85) {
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

char axis_name(int a) { return static_cast<char>('x' + a); }

}  // namespace

bool BindOptions::valid(std::string* why) const {
    auto fail = [&](const std::string& w) {
        if (why) *why = w;
        return false;
    };
    if (up_axis != 0 && up_axis != 'x' && up_axis != 'y' && up_axis != 'z') return fail("--up-axis must be auto, x, y or z");
    if (mesh_units_mm < 0 || !std::isfinite(mesh_units_mm)) return fail("--units must be auto, mm, cm or m");
    if (neutral_frame && *neutral_frame < 0) return fail("--neutral-frame must be >= 0");
    if (!(jig_tolerance_mm > 0)) return fail("the jig tolerance must be > 0 mm");
    if (!(flag_mm > 0)) return fail("the flag threshold must be > 0 mm");
    if (!(band_margin >= 1)) return fail("the head band margin must be >= 1");
    return true;
}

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

std::vector<int> rigid_cluster(const Take& take, double tolerance_mm, const std::vector<int>* rows, double grow) {
    const int m = take.layout.size();
    std::vector<char> allowed(static_cast<size_t>(m), rows ? 0 : 1);
    if (rows)
        for (int r : *rows) allowed[static_cast<size_t>(r)] = 1;
    const std::vector<size_t> frames = sample_frames(take.frames.size(), 800);
    // Spread of each pair's distance over the take: the 95th percentile of |d − median d|,
    // over frames where both are seen (at least half of the sampled frames).
    Eigen::MatrixXd spread = Eigen::MatrixXd::Constant(m, m, INFINITY);
    std::vector<double> d;
    for (int i = 0; i < m; ++i)
        for (int j = i + 1; j < m; ++j) {
            if (!allowed[static_cast<size_t>(i)] || !allowed[static_cast<size_t>(j)]) continue;
            d.clear();
            for (size_t k : frames) {
                const MarkerFrame& f = take.frames[k];
                if (f.valid(i) && f.valid(j) && f.P.row(i).allFinite() && f.P.row(j).allFinite())
                    d.push_back((f.P.row(i) - f.P.row(j)).norm());
            }
            if (d.size() < std::max<size_t>(3, frames.size() / 2)) continue;
            const double med = median(d);
            for (double& x : d) x = std::abs(x - med);
            std::sort(d.begin(), d.end());
            spread(i, j) = spread(j, i) = d[static_cast<size_t>(0.95 * static_cast<double>(d.size() - 1))];
        }
    std::vector<int> best;
    double best_mean = INFINITY;
    for (int i = 0; i < m; ++i) {
        std::vector<int> c{i};
        std::vector<int> order;
        for (int j = 0; j < m; ++j)
            if (j != i && spread(i, j) <= tolerance_mm) order.push_back(j);
        std::sort(order.begin(), order.end(), [&](int a, int b) { return spread(i, a) < spread(i, b); });
        for (int j : order) {
            bool ok = true;
            for (int k : c) ok = ok && spread(j, k) <= tolerance_mm;
            if (ok) c.push_back(j);
        }
        if (c.size() < 3) continue;
        double mean = 0;
        int pairs = 0;
        for (size_t a = 0; a < c.size(); ++a)
            for (size_t b = a + 1; b < c.size(); ++b) {
                mean += spread(c[a], c[b]);
                ++pairs;
            }
        mean /= pairs;
        if (c.size() > best.size() || (c.size() == best.size() && mean < best_mean)) {
            best = c;
            best_mean = mean;
        }
    }
    // Grow: markers within `grow` × the tolerance of every member.
    if (!best.empty() && grow > 1)
        for (int j = 0; j < m; ++j) {
            if (std::find(best.begin(), best.end(), j) != best.end()) continue;
            bool ok = true;
            for (int k : best) ok = ok && spread(j, k) <= grow * tolerance_mm;
            if (ok) best.push_back(j);
        }
    std::sort(best.begin(), best.end());
    return best;
}

HeadBand head_band(const Take& take, const std::vector<int>& rows, double margin) {
    HeadBand hb;
    const int n = static_cast<int>(rows.size());
    if (n < 3) {
        hb.note = "fewer than 3 markers";
        return hb;
    }
    const std::vector<size_t> frames = sample_frames(take.frames.size(), 800);
    // Each pair's strain over the take: the 95th percentile of |d − median d| over median d
    // (%), over the frames where both are seen (at least half of them); its median length, mm.
    Eigen::MatrixXd st = Eigen::MatrixXd::Constant(n, n, INFINITY), len = Eigen::MatrixXd::Zero(n, n);
    std::vector<double> d;
    for (int a = 0; a < n; ++a)
        for (int b = a + 1; b < n; ++b) {
            const int i = rows[static_cast<size_t>(a)], j = rows[static_cast<size_t>(b)];
            d.clear();
            for (size_t k : frames) {
                const MarkerFrame& f = take.frames[k];
                if (f.valid(i) && f.valid(j) && f.P.row(i).allFinite() && f.P.row(j).allFinite())
                    d.push_back((f.P.row(i) - f.P.row(j)).norm());
            }
            if (d.size() < std::max<size_t>(3, frames.size() / 2)) continue;
            const double med = median(d);
            if (!(med > 1)) continue;  // two labels on one marker
            for (double& x : d) x = std::abs(x - med);
            std::sort(d.begin(), d.end());
            const double spread = d[static_cast<size_t>(0.95 * static_cast<double>(d.size() - 1))];
            st(a, b) = st(b, a) = 100 * spread / med;
            len(a, b) = len(b, a) = med;
        }
    // Three markers give a head pose only off one line: the triangle's least height ≥ 10 mm.
    auto spread_out = [&](int a, int b, int c) {
        const double x = len(a, b), y = len(a, c), z = len(b, c);
        const double s = 0.5 * (x + y + z);
        const double area = std::sqrt(std::max(0.0, s * (s - x) * (s - y) * (s - z)));
        return 2 * area / std::max({x, y, z, 1e-9}) >= 10;
    };
    // The most rigid set of `size` (3 or 4) markers sharing at most `shared` with `with`.
    auto most_rigid = [&](int size, const std::vector<int>& with, int shared, std::vector<int>* out) {
        double best = INFINITY;
        std::vector<char> in(static_cast<size_t>(n), 0);
        for (int a : with) in[static_cast<size_t>(a)] = 1;
        auto ok = [&](std::initializer_list<int> set) {
            int k = 0;
            for (int a : set) k += in[static_cast<size_t>(a)];
            return with.empty() || k <= shared;
        };
        for (int a = 0; a < n; ++a)
            for (int b = a + 1; b < n; ++b) {
                const double sab = st(a, b);
                if (!(sab < best)) continue;
                for (int c = b + 1; c < n; ++c) {
                    const double sabc = std::max({sab, st(a, c), st(b, c)});
                    if (!(sabc < best)) continue;
                    if (size == 3) {
                        if (ok({a, b, c}) && spread_out(a, b, c)) {
                            best = sabc;
                            if (out) *out = {a, b, c};
                        }
                        continue;
                    }
                    for (int e = c + 1; e < n; ++e) {
                        const double s4 = std::max({sabc, st(a, e), st(b, e), st(c, e)});
                        if (!(s4 < best) || !ok({a, b, c, e})) continue;
                        if (!(spread_out(a, b, c) || spread_out(a, b, e) || spread_out(a, c, e) || spread_out(b, c, e)))
                            continue;
                        best = s4;
                        if (out) *out = {a, b, c, e};
                    }
                }
            }
        return best;
    };
    std::vector<int> quad, triple;
    const double s4 = n >= 4 ? most_rigid(4, {}, 0, &quad) : INFINITY;
    const double s3 = most_rigid(3, {}, 0, &triple);
    if (!std::isfinite(s3)) {
        hb.note = "no 3 markers off one line seen together in half of the frames";
        return hb;
    }
    // Four markers unless the best four is far less rigid than the best three (a band of
    // three, the fourth a face marker).
    const double next4 = std::isfinite(s4) ? most_rigid(4, quad, 1, nullptr) : INFINITY;
    const double next3 = most_rigid(3, triple, 1, nullptr);
    const bool four = std::isfinite(s4) && (next4 / std::max(s4, 1e-9) >= margin || next4 / std::max(s4, 1e-9) >= next3 / std::max(s3, 1e-9));
    std::vector<int> band = four ? quad : triple;
    hb.strain = four ? s4 : s3;
    hb.next_strain = four ? next4 : next3;
    // A clear band is its most rigid 3 or 4 (a band flexes by as much as a still face marker
    // moves relative to it, so more cannot be told apart). A weak one takes every marker
    // whose distance to each of it varies (mm) within half as much again as the band's own (a
    // rigid band's variation is the cameras' noise, whatever the distance): the fit sorts the
    // still face markers from the band off the skin.
    const std::vector<int> seed = band;
    const bool weak = hb.next_strain / std::max(hb.strain, 1e-9) < margin;
    double noise_mm = 0;
    for (size_t a = 0; a < seed.size(); ++a)
        for (size_t b = a + 1; b < seed.size(); ++b) noise_mm = std::max(noise_mm, st(seed[a], seed[b]) * len(seed[a], seed[b]));
    for (int x = 0; x < n; ++x) {
        if (std::find(seed.begin(), seed.end(), x) != seed.end()) continue;
        double worst = 0;
        for (int a : seed) worst = std::max(worst, st(x, a) * len(x, a));
        if (weak && worst <= 1.5 * noise_mm) band.push_back(x);
    }
    for (int a : seed) hb.seed.push_back(rows[static_cast<size_t>(a)]);
    for (int a : band) hb.rows.push_back(rows[static_cast<size_t>(a)]);
    std::sort(hb.rows.begin(), hb.rows.end());
    hb.note = std::to_string(hb.rows.size()) + " markers" + fmt(" varying %.2f %% of their distances", hb.strain) +
              (std::isfinite(hb.next_strain) ? fmt(", the next most rigid set %.2f %%", hb.next_strain) : std::string()) +
              fmt(" (confidence %.2f):", hb.confidence());
    for (int r : hb.rows) hb.note += " " + take.layout[r].name;
    return hb;
}

std::map<std::string, int> read_landmarks(const std::filesystem::path& path) {
    std::ifstream in(path);
    if (!in) throw IoError(path, "cannot open (a landmarks JSON {\"MARKER\": VERTEX, …})");
    nlohmann::json j;
    try {
        j = nlohmann::json::parse(in);
    } catch (const nlohmann::json::exception& e) {
        throw FormatError(path, std::string("not JSON: ") + e.what());
    }
    if (!j.is_object()) throw FormatError(path, "expected an object {\"MARKER\": VERTEX, …}");
    std::map<std::string, int> out;
    for (auto it = j.begin(); it != j.end(); ++it) {
        if (!it.value().is_number_integer() || it.value().get<long long>() < 0)
            throw FormatError(path, "marker " + it.key() + ": expected a vertex index >= 0");
        out[it.key()] = static_cast<int>(it.value().get<long long>());
    }
    return out;
}

BindResult bind_take(const Mesh& mesh_in, const std::filesystem::path& mesh_path, const Take& take,
                     const std::string& take_name, const BindOptions& o,
                     const std::function<void(const std::string&)>& progress) {
    auto say = [&](const std::string& s) {
        if (progress) progress(s);
    };
    std::string why;
    if (!o.valid(&why)) throw UsageError(why);
    if (const std::string mp = mesh_problem(mesh_in); !mp.empty()) throw FormatError(mesh_path, mp);
    if (take.frames.empty()) throw FormatError(take_name, "take has no frames");
    BindResult r;
    Binding& b = r.binding;
    b.mesh = mesh_path;
    b.take = take_name;
    b.flag_threshold_mm = o.flag_mm;

    // Mesh in mm.
    if (o.mesh_units_mm > 0) {
        b.mesh_units_mm = o.mesh_units_mm;
        r.units_note = fmt("%g mm per unit (given)", o.mesh_units_mm);
    } else {
        b.mesh_units_mm = auto_mesh_units_mm(mesh_in, &r.units_note);
    }
    Mesh mesh = mesh_in;
    mesh.V *= b.mesh_units_mm;
    const Eigen::MatrixX3d& V = mesh.V;

    // The mesh's symmetry plane: the coordinate axis whose mirror maps the mesh onto itself.
    const Eigen::Vector3d lo = V.colwise().minCoeff(), hi = V.colwise().maxCoeff();
    const Eigen::Vector3d centre = 0.5 * (lo + hi);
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
    say("bind: mesh " + mesh_path.filename().string() + ": " + std::to_string(mesh.vertex_count()) + " vertices, " +
        r.units_note + ", symmetric about " + std::string(1, axis_name(lr_axis)));

    // Markers seen in fewer than half of the frames (unlabelled, stray) are left out.
    const int m = take.layout.size();
    std::vector<char> used(static_cast<size_t>(m), 1);
    for (int i = 0; i < m; ++i) {
        std::int64_t seen = 0;
        for (const MarkerFrame& f : take.frames) seen += f.valid(i) && f.P.row(i).allFinite();
        if (2 * seen < take.frame_count()) {
            used[static_cast<size_t>(i)] = 0;
            r.left_out.push_back(take.layout[i].name);
        }
    }
    // Jig: the head band the user named, or the most rigid set of markers over the whole take
    // when it is clearly more rigid than any other (else face markers that held still in
    // this take could be taken for it, and the face bound upside down or shrunk).
    say("bind: looking for the rigid head markers");
    std::vector<int> seen_rows;
    for (int i = 0; i < m; ++i)
        if (used[static_cast<size_t>(i)]) seen_rows.push_back(i);
    std::vector<int> jig, band_seed;
    const bool named = o.jig_names.has_value();
    bool weak_band = false;
    std::string band_detail;
    auto refuse_band = [&] {
        throw FormatError(take_name, "no clear head band: " + band_detail +
                                         fmt("; a band needs confidence %.2g or 3 rigid markers off the skin "
                                             "(name it with --jig NAMES, or --jig none)",
                                             o.band_margin));
    };
    if (named) {
        for (const std::string& name : *o.jig_names) {
            const auto row = take.layout.index_of(name);
            if (!row) throw FormatError(take_name, "--jig marker " + name + " is not in the take");
            if (!used[static_cast<size_t>(*row)])
                throw FormatError(take_name, "--jig marker " + name + " is seen in fewer than half of the frames");
            if (std::find(jig.begin(), jig.end(), *row) == jig.end()) jig.push_back(*row);
        }
        if (jig.size() == 1 || jig.size() == 2)
            throw UsageError("--jig needs at least 3 markers (or none for a take without a head band)");
        std::sort(jig.begin(), jig.end());
        r.jig_note = jig.empty() ? "no head band (given)" : std::to_string(jig.size()) + " head band markers (given):";
        for (int j : jig) r.jig_note += " " + take.layout[j].name;
    } else {
        const HeadBand hb = head_band(take, seen_rows, o.band_margin);
        r.band_confidence = hb.confidence();
        // A band of (nearly) every marker is a face that never moved: no evidence either.
        const bool still = 10 * hb.rows.size() >= 9 * seen_rows.size();
        band_detail = still ? std::to_string(hb.rows.size()) + " of " + std::to_string(seen_rows.size()) +
                                  " markers move rigidly together (a still face)"
                            : hb.note;
        if (hb.rows.empty() || still) refuse_band();
        // Face markers as rigid as the band (they held still): the fit below must find at
        // least 3 of the rigid markers off the skin, else bind refuses.
        weak_band = hb.confidence() < o.band_margin;
        jig = hb.rows;
        if (!weak_band) band_seed = hb.seed;
        r.jig_note = std::to_string(jig.size()) + " rigid head markers, " + hb.note.substr(hb.note.find(" varying") + 1);
    }
    std::vector<char> is_jig(static_cast<size_t>(m), 0);
    for (int j : jig) is_jig[static_cast<size_t>(j)] = 1;
    std::vector<int> face_rows;
    for (int i = 0; i < m; ++i)
        if (used[static_cast<size_t>(i)] && !is_jig[static_cast<size_t>(i)]) face_rows.push_back(i);
    if (face_rows.size() < 4)
        throw FormatError(take_name, "only " + std::to_string(face_rows.size()) + " face markers (need at least 4)");
    const std::vector<int>& all_rows = seen_rows;

    // Neutral frame.
    std::int64_t neutral = 0;
    MarkerFrame averaged;
    int neutral_frames_averaged = 0;
    if (o.neutral_frame) {
        neutral = *o.neutral_frame;
        if (neutral >= take.frame_count())
            throw UsageError("--neutral-frame " + std::to_string(neutral) + " is outside the take (0.." +
                             std::to_string(take.frame_count() - 1) + ")");
        if (!all_valid(take.frames[static_cast<size_t>(neutral)], all_rows)) {
            std::string bad;
            const MarkerFrame& f = take.frames[static_cast<size_t>(neutral)];
            for (int i : all_rows)
                if (!f.valid(i)) bad += (bad.empty() ? "" : ", ") + take.layout[i].name;
            throw FormatError(take_name, "neutral frame " + std::to_string(take.first_frame + neutral) +
                                             " has no position for marker(s) " + bad + " (choose another --neutral-frame)");
        }
        r.neutral_note = "frame " + std::to_string(take.first_frame + neutral) + " (given)";
    } else {
        say("bind: choosing the neutral frame");
        std::vector<size_t> cand;
        for (size_t k : sample_frames(take.frames.size(), 3000))
            if (all_valid(take.frames[k], all_rows)) cand.push_back(k);
        if (cand.empty())
            throw FormatError(take_name, "no frame has every marker (give --neutral-frame and a take with one)");
        // Frames posed onto the first candidate by the jig (or all markers), then the frame
        // nearest the per-marker median shape.
        const std::vector<int>& pose_rows = jig.size() >= 3 ? jig : all_rows;
        const Positions ref = rows_of(take.frames[cand[0]], pose_rows);
        std::vector<Positions> aligned;
        for (size_t k : cand) {
            const auto T = rigid_alignment(rows_of(take.frames[k], pose_rows), ref);
            Positions P = rows_of(take.frames[k], face_rows);
            if (T) P = ((T->linear() * P.transpose()).colwise() + T->translation()).transpose();
            aligned.push_back(P);
        }
        Positions med(static_cast<Eigen::Index>(face_rows.size()), 3);
        std::vector<double> col(aligned.size());
        for (Eigen::Index i = 0; i < med.rows(); ++i)
            for (int c = 0; c < 3; ++c) {
                for (size_t k = 0; k < aligned.size(); ++k) col[k] = aligned[k](i, c);
                med(i, c) = median(col);
            }
        double bd = INFINITY;
        size_t best = 0;
        for (size_t k = 0; k < aligned.size(); ++k) {
            const double d = (aligned[k] - med).rowwise().squaredNorm().mean();
            if (d < bd) {
                bd = d;
                best = k;
            }
        }
        neutral = static_cast<std::int64_t>(cand[best]);
        // The neutral shape: the frames nearest the median face (a tenth of them, at most 60)
        // posed onto the chosen one and averaged, so that one frame's noise is not bound.
        std::vector<size_t> near(aligned.size());
        std::iota(near.begin(), near.end(), 0);
        std::vector<double> dm(aligned.size());
        for (size_t k = 0; k < aligned.size(); ++k) dm[k] = (aligned[k] - med).rowwise().squaredNorm().mean();
        std::sort(near.begin(), near.end(), [&](size_t a, size_t c) { return dm[a] < dm[c]; });
        near.resize(std::clamp<size_t>(aligned.size() / 10, 1, 60));
        const MarkerFrame& f0 = take.frames[cand[best]];
        const Positions target = rows_of(f0, pose_rows);
        Positions sum = Positions::Zero(m, 3);
        int used_frames = 0;
        for (size_t k : near) {
            const MarkerFrame& f = take.frames[cand[k]];
            const auto T = rigid_alignment(rows_of(f, pose_rows), target);
            if (!T) continue;
            for (int i : all_rows) sum.row(i) += (*T * Eigen::Vector3d(f.P.row(i).transpose())).transpose();
            ++used_frames;
        }
        averaged = f0;
        if (used_frames > 0)
            for (int i : all_rows) averaged.P.row(i) = sum.row(i) / used_frames;
        neutral_frames_averaged = used_frames;
        r.neutral_note = "frame " + std::to_string(take.first_frame + neutral) +
                         fmt(" (every marker seen, %.2f mm RMS from the median face of %.0f frames; ", std::sqrt(bd),
                             static_cast<double>(cand.size())) +
                         std::to_string(neutral_frames_averaged) + " frames nearest it averaged)";
    }
    b.neutral_frame = neutral;

    const MarkerFrame& nf = neutral_frames_averaged > 0 ? averaged : take.frames[static_cast<size_t>(neutral)];

    // Surface: the mesh's components; the fit starts on the largest and ends on the one the
    // markers land on.
    int ncomp = 0;
    const std::vector<int> comp = face_components(mesh.vertex_count(), mesh.F, &ncomp);
    auto faces_of = [&](int c) {
        std::vector<int> fs;
        for (size_t f = 0; f < comp.size(); ++f)
            if (comp[f] == c) fs.push_back(static_cast<int>(f));
        return fs;
    };
    const SurfaceIndex whole(V, mesh.F);

    // The fit, twice: first every marker (the head band off the skin is trimmed away as
    // outliers), which tells the rigid cluster's markers on the skin (a nose bridge, a
    // forehead that did not move: still face markers) from the head band off it; then the
    // face markers alone.
    Positions X;
    Eigen::Vector3d cx;
    Fit best;
    std::unique_ptr<SurfaceIndex> surface_ptr;
    const std::vector<int> cluster = jig;
    bool weak_split_ok = true;
    std::string weak_split_note;
    std::vector<int> non_cluster = face_rows;
    for (int pass = jig.empty() || named ? 1 : 0; pass < 5; ++pass) {
    const double keep = pass == 0 ? 0.75 : 0.85;
    if (pass >= 2) say("bind: settling the head band");
    X = rows_of(nf, pass == 0 ? all_rows : face_rows);

    // Initial guesses.
    cx = X.colwise().mean().transpose();
    const Positions Xc = X.rowwise() - cx.transpose();
    std::vector<Similarity> starts;
    if (pass >= 2 || (pass == 1 && !o.landmarks.empty() && std::isfinite(best.score))) {
        starts.push_back(best.T);  // settling the jig: refine the pose found
    } else if (!o.landmarks.empty()) {
        std::vector<int> rows, verts;
        for (const auto& [name, v] : o.landmarks) {
            const auto row = take.layout.index_of(name);
            if (!row) throw FormatError(take_name, "landmark marker " + name + " is not in the take");
            if (!used[static_cast<size_t>(*row)])
                throw FormatError(take_name, "landmark marker " + name + " is seen in fewer than half of the frames");
            if (v >= mesh.vertex_count())
                throw FormatError(mesh_path, "landmark vertex " + std::to_string(v) + " (" + name + ") is outside the mesh");
            rows.push_back(*row);
            verts.push_back(v);
        }
        if (rows.size() < 3) throw UsageError("--landmarks needs at least 3 marker → vertex pairs");
        Positions A = rows_of(nf, rows), B(static_cast<Eigen::Index>(rows.size()), 3);
        for (size_t k = 0; k < verts.size(); ++k) B.row(static_cast<Eigen::Index>(k)) = V.row(verts[k]);
        starts.push_back(umeyama_fit(A, B, std::vector<double>(rows.size(), 1.0), true));
    } else {
        // The markers' own frame: depth = least principal axis, lateral = their symmetry
        // plane's normal (searched in the plane across the depth), up = depth × lateral.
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
    }
    if (pass == 1 && std::isfinite(best.score)) starts.push_back(best.T);  // the all-markers pose
    r.starts = std::max(r.starts, static_cast<int>(starts.size()));
    say("bind: fitting " + std::to_string(X.rows()) + (pass == 0 ? " markers" : " face markers") + " of frame " + std::to_string(neutral) +
        " to the mesh (" + std::to_string(starts.size()) + " initial guesses)");
    std::vector<Fit> fits(starts.size());
#pragma omp parallel for schedule(dynamic)
    for (int k = 0; k < static_cast<int>(starts.size()); ++k)
        fits[static_cast<size_t>(k)] = icp(X, whole, starts[static_cast<size_t>(k)], 40, 1.0, 1.0, keep);
    std::vector<size_t> order(fits.size());
    std::iota(order.begin(), order.end(), 0);
    std::sort(order.begin(), order.end(), [&](size_t a, size_t c) { return fits[a].score < fits[c].score; });
    best = fits[order[0]];
    if (order.size() > 1) r.second_score_mm = INFINITY;
    for (size_t k = 1; k < order.size(); ++k) {
        // The next fit that is a different pose (rotation more than 20° away).
        const Eigen::AngleAxisd d(fits[order[k]].T.R * best.T.R.transpose());
        if (std::abs(d.angle()) > 20 * M_PI / 180) {
            r.second_score_mm = fits[order[k]].score;
            break;
        }
    }
    // Rigid first (a free scale lets a wrong pose shrink onto a patch), then the scale: a
    // human face in mm on a human face in mm, within a third.
    // The few best rigid poses each refined with scale; the best of those wins (a wrong pose
    // can beat the right one at the wrong scale).
    {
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
    }
    // Refine on the component most markers land on.
    std::vector<int> votes(static_cast<size_t>(std::max(1, ncomp)), 0);
    for (Eigen::Index i = 0; i < X.rows(); ++i) {
        const SurfaceIndex::Hit h = whole.closest(best.T.apply(X.row(i).transpose()));
        ++votes[static_cast<size_t>(comp[static_cast<size_t>(h.face)])];
    }
    const int skin = static_cast<int>(std::max_element(votes.begin(), votes.end()) - votes.begin());
    surface_ptr = std::make_unique<SurfaceIndex>(V, mesh.F, faces_of(skin));
    say("bind: refining on mesh component " + std::to_string(skin) + " of " + std::to_string(ncomp));
    best = icp(X, *surface_ptr, best.T, 60, 0.75, 1.33, keep);
    if (cluster.empty() || named) break;  // a band the user named is kept as named
    std::vector<int> off_skin, on_skin;
    double nearest_off = INFINITY;
    for (int j : cluster) {
        const SurfaceIndex::Hit h = surface_ptr->closest(best.T.apply(nf.P.row(j).transpose()));
        const bool seed = std::find(band_seed.begin(), band_seed.end(), j) != band_seed.end();
        (h.distance < 4 && !seed ? on_skin : off_skin).push_back(j);  // the most rigid set stays
        if (h.distance >= 4) nearest_off = std::min(nearest_off, h.distance);
    }
    if (weak_band) {
        // Told from the face by the fit only when the band is clearly off the skin: nearer
        // than twice the face markers' own distance (90th percentile) it may be face markers
        // of a face unlike the mesh.
        std::vector<double> dface;
        for (int j : non_cluster) dface.push_back(surface_ptr->closest(best.T.apply(nf.P.row(j).transpose())).distance);
        std::sort(dface.begin(), dface.end());
        const double p90 = dface.empty() ? 0 : dface[static_cast<size_t>(0.9 * static_cast<double>(dface.size() - 1))];
        weak_split_ok = off_skin.size() >= 3 && nearest_off >= 2 * p90;  // judged on the last pass
        weak_split_note = fmt("; %.0f rigid markers off the skin, the nearest %.1f mm from it",
                              static_cast<double>(off_skin.size()), std::isfinite(nearest_off) ? nearest_off : 0.0) +
                          fmt(" (face markers: 90 %% within %.1f mm)", p90);
    }
    if (off_skin.size() < 3) {  // no band off the skin: the whole cluster is the jig
        off_skin = cluster;
        on_skin.clear();
    }
    std::vector<int> rows = non_cluster;
    rows.insert(rows.end(), on_skin.begin(), on_skin.end());
    std::sort(rows.begin(), rows.end());
    if (pass > 0 && rows == face_rows) break;  // settled
    face_rows = rows;
    jig = off_skin;
    std::fill(is_jig.begin(), is_jig.end(), 0);
    for (int j : jig) is_jig[static_cast<size_t>(j)] = 1;
    r.jig_note = std::to_string(jig.size()) + " rigid head markers off the skin" +
                 fmt(" (rigidity confidence %.2f", r.band_confidence) +
                 (weak_band ? ", weak: told from the still face markers by the fit):" : "):");
    for (int j : jig) r.jig_note += " " + take.layout[j].name;
    if (!on_skin.empty()) r.jig_note += "; " + std::to_string(on_skin.size()) + " more rigid with them on the skin";
    }
    if (weak_band && !weak_split_ok) {
        band_detail += weak_split_note;
        refuse_band();
    }
    const SurfaceIndex& surface = *surface_ptr;
    r.best_score_mm = best.score;
    b.take_to_mesh = best.T;

    // Rigid placement of the actor in mesh space: the similarity without its scale, about
    // the face markers' centroid (head space as the live engine makes it from jig_rest).
    const Similarity& T = best.T;
    const Eigen::Vector3d t_rigid = T.apply(cx) - T.R * cx;
    auto rigid = [&](const Eigen::Vector3d& x) -> Eigen::Vector3d { return T.R * x + t_rigid; };
    std::vector<double> dist;
    for (size_t k = 0; k < face_rows.size(); ++k) {
        const int row = face_rows[k];
        const Eigen::Vector3d x = nf.P.row(row).transpose();
        const SurfaceIndex::Hit h = surface.closest(T.apply(x));
        BoundMarker bm;
        bm.name = take.layout[row].name;
        bm.vertex = h.vertex;
        bm.distance_mm = h.distance;
        bm.head = rigid(x);
        bm.surface = h.point;
        b.markers.push_back(bm);
        dist.push_back(h.distance);
        if (h.distance > o.flag_mm) r.flagged.push_back(bm.name);
    }
    for (int j : jig) b.jig.push_back({take.layout[j].name, rigid(nf.P.row(j).transpose())});
    r.median_mm = median(dist);
    r.max_mm = *std::max_element(dist.begin(), dist.end());
    double ss = 0;
    for (double d : dist) ss += d * d;
    r.rms_mm = std::sqrt(ss / static_cast<double>(dist.size()));

    // Face frame on the mesh: lateral = the symmetry axis; forward = the mean surface normal
    // under the markers; up = forward × lateral, signed by the jig (above the face) or else
    // the take's +z.
    FaceLandmarks& L = r.landmarks;
    const Eigen::MatrixX3d N = vertex_normals(V, mesh.F);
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

    // Landmarks from the skin component's profile: the nose tip is the most forward point
    // near the symmetry plane within the markers' height; the mouth line is the deepest
    // point of the profile between the two lips below it; the eyes are the deepest points
    // of the face ±32 mm from the plane, above the nose tip.
    const double cl = centre.dot(lat);
    double umin = INFINITY, umax = -INFINITY;
    for (const BoundMarker& bm : b.markers) {
        umin = std::min(umin, bm.surface.dot(up));
        umax = std::max(umax, bm.surface.dot(up));
    }
    const std::vector<int>& sv = surface.vertices();
    auto profile = [&](double x0, double x1, double u0, double u1, double bin) {
        const int nb = std::max(1, static_cast<int>(std::ceil((u1 - u0) / bin)));
        std::vector<double> g(static_cast<size_t>(nb), -INFINITY);
        std::vector<int> gv(static_cast<size_t>(nb), -1);
        for (int v : sv) {
            const Eigen::Vector3d p = V.row(v).transpose();
            const double x = std::abs(p.dot(lat) - cl), u = p.dot(up);
            if (x < x0 || x > x1 || u < u0 || u >= u1) continue;
            const int k = std::min(nb - 1, static_cast<int>((u - u0) / bin));
            if (p.dot(fwd) > g[static_cast<size_t>(k)]) {
                g[static_cast<size_t>(k)] = p.dot(fwd);
                gv[static_cast<size_t>(k)] = v;
            }
        }
        return std::pair{g, gv};
    };
    {
        auto [g, gv] = profile(0, 5, umin - 10, umax + 10, 1.0);
        size_t k = static_cast<size_t>(std::max_element(g.begin(), g.end()) - g.begin());
        L.nose_tip = gv[k] >= 0 ? Eigen::Vector3d(V.row(gv[k]).transpose()) : face_c;
    }
    const double un = L.nose_tip.dot(up);
    {
        const double u0 = un - 60, u1 = un - 12;
        auto [g, gv] = profile(0, 4, u0, u1, 1.0);
        // Lips: the most forward bins of the upper and lower halves; the mouth line: the
        // deepest bin between them.
        int hi_k = -1, lo_k = -1;
        const int nb = static_cast<int>(g.size());
        for (int k = 0; k < nb; ++k) {
            if (!std::isfinite(g[static_cast<size_t>(k)])) continue;
            const double u = u0 + k + 0.5;
            if (u > un - 32) {
                if (hi_k < 0 || g[static_cast<size_t>(k)] > g[static_cast<size_t>(hi_k)]) hi_k = k;
            } else if (lo_k < 0 || g[static_cast<size_t>(k)] > g[static_cast<size_t>(lo_k)]) {
                lo_k = k;
            }
        }
        double um = un - 30;
        if (hi_k >= 0 && lo_k >= 0) {
            int mk = -1;
            for (int k = lo_k; k <= hi_k; ++k)
                if (std::isfinite(g[static_cast<size_t>(k)]) &&
                    (mk < 0 || g[static_cast<size_t>(k)] < g[static_cast<size_t>(mk)]))
                    mk = k;
            if (mk >= 0 && mk != lo_k && mk != hi_k) um = u0 + mk + 0.5;
        }
        L.mouth = L.nose_tip + (um - un) * up - 8 * fwd;
    }
    const double um = L.mouth.dot(up);
    const double D = std::max(15.0, un - um);  // nose tip to mouth line, mm
    {
        // Eyes: the deepest bin of the face 22–42 mm from the plane, between half and 1.1 ×
        // D above the nose tip (ICT: 0.8 D); else 0.8 D.
        auto [g, gv] = profile(22, 42, un + 0.5 * D, un + 1.1 * D, 2.0);
        int k = -1;
        for (int i = 1; i + 1 < static_cast<int>(g.size()); ++i)
            if (std::isfinite(g[static_cast<size_t>(i)]) && (k < 0 || g[static_cast<size_t>(i)] < g[static_cast<size_t>(k)]))
                k = i;
        const double ue = k >= 0 ? un + 0.5 * D + 2.0 * k + 1.0 : un + 0.8 * D;
        L.eye_l = L.nose_tip + (ue - un) * up + 32 * lat - 20 * fwd;
        L.eye_r = L.nose_tip + (ue - un) * up - 32 * lat - 20 * fwd;
    }
    const double ue = L.eye_l.dot(up);

    // Groups from the place on the face (D: nose tip to mouth line, about 30 mm).
    // Proportions from the ICT face (D = 37.7 mm there): eyes 0.8 D above the nose tip,
    // brows 0.75 D above the eyes, mouth corners 0.67 D out, chin 1.1 D below the mouth.
    for (BoundMarker& bm : b.markers) {
        const Eigen::Vector3d p = bm.surface;
        const double x = std::abs(p.dot(lat) - cl), u = p.dot(up);
        MarkerGroup g = MarkerGroup::Cheek;
        if (std::abs(u - um) < 0.4 * D && x < 0.75 * D) {
            g = (x > 0.55 * D && std::abs(u - um) < 0.2 * D) ? MarkerGroup::Other
                : u >= um                                  ? MarkerGroup::LipUpper
                                                           : MarkerGroup::LipLower;
        } else if (u < um - 0.4 * D) {
            g = x < 0.8 * D ? MarkerGroup::Chin : MarkerGroup::Jaw;
        } else if (u < um && x > 1.3 * D) {
            g = MarkerGroup::Jaw;
        } else if (u > ue + 1.1 * D) {
            g = MarkerGroup::Forehead;
        } else if (u > ue + 0.35 * D) {
            g = MarkerGroup::Brow;
        } else if (x < 0.55 * D && u > un - 0.4 * D && u < ue) {
            g = MarkerGroup::Nose;
        } else if (x < 0.35 * D && u >= ue) {
            g = MarkerGroup::Nose;  // the bridge, between the eyes
        }
        bm.group = g;
    }
    r.landmarks_note = fmt("nose tip %.0f mm above the mouth line, eyes %.0f mm above the nose tip", D, ue - un);
    return r;
}

}  // namespace mofrag::bind
