#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <initializer_list>

#include "bind/detail/stages.h"
#include "core/error.h"

namespace mofrag::bind {

using namespace detail;

namespace {

// Each pair's strain over the take: the 95th percentile of |d − median d| over median d
// (%), over the frames where both are seen (at least half of them); its median length, mm.
struct Strains {
    Eigen::MatrixXd st, len;  // #rows × #rows
};

Strains pair_strains(const Take& take, const std::vector<int>& rows) {
    const int n = static_cast<int>(rows.size());
    const std::vector<size_t> frames = sample_frames(take.frames.size(), 800);
    Eigen::MatrixXd st = Eigen::MatrixXd::Constant(n, n, INFINITY), len = Eigen::MatrixXd::Zero(n, n);
    for (int a = 0; a < n; ++a)
        for (int b = a + 1; b < n; ++b) {
            const int i = rows[static_cast<size_t>(a)], j = rows[static_cast<size_t>(b)];
            double spread = 0, med = 0;
            if (!pair_spread(take, frames, i, j, &spread, &med)) continue;
            if (!(med > 1)) continue;  // two labels on one marker
            st(a, b) = st(b, a) = 100 * spread / med;
            len(a, b) = len(b, a) = med;
        }
    return {st, len};
}

// Three markers give a head pose only off one line: the triangle's least height ≥ 10 mm.
bool spread_out(const Strains& s, int a, int b, int c) {
    const double x = s.len(a, b), y = s.len(a, c), z = s.len(b, c);
    const double h = 0.5 * (x + y + z);
    const double area = std::sqrt(std::max(0.0, h * (h - x) * (h - y) * (h - z)));
    return 2 * area / std::max({x, y, z, 1e-9}) >= 10;
}

// The most rigid set of `size` (3 or 4) markers sharing at most `shared` with `with`.
double most_rigid(const Strains& s, int size, const std::vector<int>& with, int shared, std::vector<int>* out) {
    const Eigen::MatrixXd& st = s.st;
    const int n = static_cast<int>(st.rows());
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
                    if (ok({a, b, c}) && spread_out(s, a, b, c)) {
                        best = sabc;
                        if (out) *out = {a, b, c};
                    }
                    continue;
                }
                for (int e = c + 1; e < n; ++e) {
                    const double s4 = std::max({sabc, st(a, e), st(b, e), st(c, e)});
                    if (!(s4 < best) || !ok({a, b, c, e})) continue;
                    if (!(spread_out(s, a, b, c) || spread_out(s, a, b, e) || spread_out(s, a, c, e) || spread_out(s, b, c, e)))
                        continue;
                    best = s4;
                    if (out) *out = {a, b, c, e};
                }
            }
        }
    return best;
}

}  // namespace

bool detail::pair_spread(const Take& take, const std::vector<size_t>& frames, int i, int j, double* spread_mm,
                         double* median_mm) {
    std::vector<double> d;
    for (size_t k : frames) {
        const MarkerFrame& f = take.frames[k];
        if (f.valid(i) && f.valid(j) && f.P.row(i).allFinite() && f.P.row(j).allFinite())
            d.push_back((f.P.row(i) - f.P.row(j)).norm());
    }
    if (d.size() < std::max<size_t>(3, frames.size() / 2)) return false;
    const double med = median(d);
    for (double& x : d) x = std::abs(x - med);
    std::sort(d.begin(), d.end());
    *spread_mm = d[static_cast<size_t>(0.95 * static_cast<double>(d.size() - 1))];
    *median_mm = med;
    return true;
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
    for (int i = 0; i < m; ++i)
        for (int j = i + 1; j < m; ++j) {
            if (!allowed[static_cast<size_t>(i)] || !allowed[static_cast<size_t>(j)]) continue;
            double s = 0, med = 0;
            if (pair_spread(take, frames, i, j, &s, &med)) spread(i, j) = spread(j, i) = s;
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
    const Strains s = pair_strains(take, rows);
    const Eigen::MatrixXd& st = s.st;
    const Eigen::MatrixXd& len = s.len;
    std::vector<int> quad, triple;
    const double s4 = n >= 4 ? most_rigid(s, 4, {}, 0, &quad) : INFINITY;
    const double s3 = most_rigid(s, 3, {}, 0, &triple);
    if (!std::isfinite(s3)) {
        hb.note = "no 3 markers off one line seen together in half of the frames";
        return hb;
    }
    // Four markers unless the best four is far less rigid than the best three (a band of
    // three, the fourth a face marker).
    const double next4 = std::isfinite(s4) ? most_rigid(s, 4, quad, 1, nullptr) : INFINITY;
    const double next3 = most_rigid(s, 3, triple, 1, nullptr);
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


void detail::refuse_band(const std::string& take_name, const std::string& detail, double margin) {
    throw FormatError(take_name, "no clear head band: " + detail +
                                     fmt("; a band needs confidence %.2g or 3 rigid markers off the skin "
                                         "(name it with --jig NAMES, or --jig none)",
                                         margin));
}

namespace {

// The head band named with --jig, in row order, with r.jig_note.
std::vector<int> named_band(const Take& take, const std::string& take_name, const BindOptions& o,
                            const std::vector<char>& used, BindResult& r) {
    std::vector<int> jig;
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
    return jig;
}

}  // namespace

MarkerSets detail::marker_sets(const Take& take, const std::string& take_name, const BindOptions& o, BindResult& r,
                               const std::function<void(const std::string&)>& say) {
    MarkerSets ms;
    // Markers seen in fewer than half of the frames (unlabelled, stray) are left out.
    const int m = take.layout.size();
    ms.used.assign(static_cast<size_t>(m), 1);
    for (int i = 0; i < m; ++i) {
        std::int64_t seen = 0;
        for (const MarkerFrame& f : take.frames) seen += f.valid(i) && f.P.row(i).allFinite();
        if (2 * seen < take.frame_count()) {
            ms.used[static_cast<size_t>(i)] = 0;
            r.left_out.push_back(take.layout[i].name);
        }
    }
    // Jig: the head band the user named, or the most rigid set of markers over the whole take
    // when it is clearly more rigid than any other (else face markers that held still in
    // this take could be taken for it, and the face bound upside down or shrunk).
    say("bind: looking for the rigid head markers");
    for (int i = 0; i < m; ++i)
        if (ms.used[static_cast<size_t>(i)]) ms.seen_rows.push_back(i);
    ms.named = o.jig_names.has_value();
    if (ms.named) {
        ms.jig = named_band(take, take_name, o, ms.used, r);
    } else {
        const HeadBand hb = head_band(take, ms.seen_rows, o.band_margin);
        r.band_confidence = hb.confidence();
        // A band of (nearly) every marker is a face that never moved: no evidence either.
        const bool still = 10 * hb.rows.size() >= 9 * ms.seen_rows.size();
        ms.band_detail = still ? std::to_string(hb.rows.size()) + " of " + std::to_string(ms.seen_rows.size()) +
                                     " markers move rigidly together (a still face)"
                               : hb.note;
        if (hb.rows.empty() || still) refuse_band(take_name, ms.band_detail, o.band_margin);
        // Face markers as rigid as the band (they held still): the fit below must find at
        // least 3 of the rigid markers off the skin, else bind refuses.
        ms.weak_band = hb.confidence() < o.band_margin;
        ms.jig = hb.rows;
        if (!ms.weak_band) ms.band_seed = hb.seed;
        r.jig_note = std::to_string(ms.jig.size()) + " rigid head markers, " + hb.note.substr(hb.note.find(" varying") + 1);
    }
    std::vector<char> is_jig(static_cast<size_t>(m), 0);
    for (int j : ms.jig) is_jig[static_cast<size_t>(j)] = 1;
    for (int i = 0; i < m; ++i)
        if (ms.used[static_cast<size_t>(i)] && !is_jig[static_cast<size_t>(i)]) ms.face_rows.push_back(i);
    if (ms.face_rows.size() < 4)
        throw FormatError(take_name, "only " + std::to_string(ms.face_rows.size()) + " face markers (need at least 4)");
    return ms;
}

}  // namespace mofrag::bind
