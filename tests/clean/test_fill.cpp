// Offline gap filling and the whole offline cleaner (clean()), including bad input.
#include <gtest/gtest.h>

#include <cmath>
#include <iostream>
#include <random>

#include "clean/clean.h"
#include "clean/gap_fill.h"
#include "core/error.h"
#include "tests/clean/ground_truth.h"

namespace mofrag::clean {
namespace {

using test::GroundTruth;
using test::GroundTruthOptions;
using test::make_ground_truth;

// The DCT-II diagonalises the reflective-boundary Laplacian the DCT fill penalises:
// Cᵀ diag(2 − 2cos(kπ/n)) C equals tridiag(−1, 2, −1) with 1 in both corners.
TEST(CleanFill, DctDiagonalisesReflectiveLaplacian) {
    const int n = 17;
    Eigen::MatrixXd C(n, n), A = Eigen::MatrixXd::Zero(n, n);
    for (int k = 0; k < n; ++k)
        for (int i = 0; i < n; ++i)
            C(k, i) = std::sqrt((k == 0 ? 1.0 : 2.0) / n) * std::cos(M_PI * k * (i + 0.5) / n);
    Eigen::VectorXd lam(n);
    for (int k = 0; k < n; ++k) lam(k) = 2 - 2 * std::cos(k * M_PI / n);
    for (int i = 0; i < n; ++i) {
        A(i, i) = (i == 0 || i == n - 1) ? 1 : 2;
        if (i > 0) A(i, i - 1) = -1;
        if (i + 1 < n) A(i, i + 1) = -1;
    }
    EXPECT_LT((C.transpose() * lam.asDiagonal() * C - A).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(CleanFill, FindGapsReportsRuns) {
    GroundTruthOptions go;
    go.frames = 60;
    go.gaps_per_marker = 0;
    go.spike_probability = 0;
    GroundTruth g = make_ground_truth(go);
    const int m = g.face[0];
    for (int t : {0, 1, 10, 11, 12, 59}) g.measured.frames[static_cast<size_t>(t)].state[static_cast<size_t>(m)] = SampleState::Occluded;
    g.measured.frames[30].state[static_cast<size_t>(m)] = SampleState::Rejected;
    const auto gaps = find_gaps(g.measured, m);
    ASSERT_EQ(gaps.size(), 4u);
    EXPECT_EQ(gaps[0].start, 0);
    EXPECT_EQ(gaps[0].length, 2);
    EXPECT_EQ(gaps[1].start, 10);
    EXPECT_EQ(gaps[1].length, 3);
    EXPECT_EQ(gaps[2].start, 30);
    EXPECT_EQ(gaps[2].length, 1);
    EXPECT_EQ(gaps[3].start, 59);
}

// Artificial gaps in generated data (correlated face motion, head motion, 0.3 mm noise):
// every method fills, PCA (which sees the other markers) beats DCT on long gaps, and the
// automatic choice is never much worse than the better of the two.
TEST(CleanFill, MethodsAgainstTruthOnGeneratedData) {
    GroundTruthOptions go;
    go.gaps_per_marker = 0;
    go.spike_probability = 0;
    go.frames = 1500;
    const GroundTruth g = make_ground_truth(go);
    GapFillOptions o;
    o.rigid_rows = g.jig;
    std::mt19937 rng(7);
    for (int len : {10, 40}) {
        double e_dct = 0, e_pca = 0, e_auto = 0;
        int n = 0;
        for (int trial = 0; trial < 12; ++trial) {
            const int m = g.face[static_cast<size_t>(trial) % g.face.size()];
            const int start = 100 + static_cast<int>(rng() % static_cast<unsigned>(go.frames - 200 - len));
            GapFiller f(g.measured, o);
            const Gap gap{m, start, len};
            f.hide(gap);
            auto err = [&](FillMethod meth) {
                const auto e = f.estimate(gap, meth);
                EXPECT_TRUE(e.has_value()) << fill_method_name(meth);
                if (!e) return 1e9;
                double s = 0;
                for (int i = 0; i < len; ++i)
                    s += (e->row(i) - g.truth.frames[static_cast<size_t>(start + i)].P.row(m)).norm();
                return s / len;
            };
            e_dct += err(FillMethod::Dct);
            e_pca += err(FillMethod::Pca);
            e_auto += err(FillMethod::Auto);
            ++n;
        }
        e_dct /= n;
        e_pca /= n;
        e_auto /= n;
        std::cout << "[ measure  ] generated gaps of " << len << ": DCT " << e_dct << " mm, PCA " << e_pca << " mm, auto "
                  << e_auto << " mm\n";
        EXPECT_LT(e_auto, 1.15 * std::min(e_dct, e_pca) + 0.05) << len;
        if (len >= 40) {
            EXPECT_LT(e_pca, e_dct);
        }
        EXPECT_LT(e_pca, 1.5);
    }
}

// clean(): filled samples are flagged Filled, long gaps stay occluded, spikes are rejected
// and filled, the result is closer to truth than the raw take.
TEST(CleanTake, CleansGeneratedTake) {
    GroundTruthOptions go;
    go.gap_max = 60;
    const GroundTruth g = make_ground_truth(go);
    Take in = g.measured;
    // One gap longer than max_gap.
    for (int t = 200; t < 350; ++t) in.frames[static_cast<size_t>(t)].state[static_cast<size_t>(g.face[3])] = SampleState::Occluded;
    CleanOptions o;
    o.fill.max_gap = 100;
    const CleanResult r = clean(in, o);
    ASSERT_EQ(r.take.frame_count(), in.frame_count());
    long filled = 0, spikes = 0, spikes_fixed = 0;
    double se = 0, sr = 0;
    long n = 0;
    for (size_t t = 0; t < in.frames.size(); ++t)
        for (int i = 0; i < in.marker_count(); ++i) {
            const SampleState before = in.frames[t].state[static_cast<size_t>(i)];
            const SampleState after = r.take.frames[t].state[static_cast<size_t>(i)];
            if (before != SampleState::Measured) {
                if (after == SampleState::Filled) ++filled;
                else EXPECT_EQ(after, SampleState::Occluded);
                continue;
            }
            if (g.spike[t][static_cast<size_t>(i)]) {
                ++spikes;
                spikes_fixed += after == SampleState::Filled;
                continue;
            }
            EXPECT_EQ(after, SampleState::Measured);
            const Eigen::RowVector3d tr = g.truth.frames[t].P.row(i);
            se += (r.take.frames[t].P.row(i) - tr).squaredNorm();
            sr += (in.frames[t].P.row(i) - tr).squaredNorm();
            ++n;
        }
    for (int t = 200; t < 350; ++t)
        EXPECT_EQ(r.take.frames[static_cast<size_t>(t)].state[static_cast<size_t>(g.face[3])], SampleState::Occluded);
    EXPECT_EQ(filled, r.report.samples_filled - spikes_fixed);
    EXPECT_EQ(spikes_fixed, spikes);
    EXPECT_GE(r.report.rejected, spikes);
    EXPECT_LT(std::sqrt(se / n), 0.35 * std::sqrt(sr / n));
    EXPECT_EQ(r.report.per_marker[static_cast<size_t>(g.face[3])].fill.too_long, 1);
    EXPECT_EQ(r.report.jig_source, "layout");
    const std::string json = clean_report_json(r.report);
    EXPECT_NE(json.find("\"outliers_rejected\""), std::string::npos);
    EXPECT_NE(json.find("\"gaps_filled\""), std::string::npos);
}

TEST(CleanTake, StabilizeReportsResidual) {
    GroundTruthOptions go;
    go.frames = 500;
    const GroundTruth g = make_ground_truth(go);
    CleanOptions o;
    o.stabilize = true;
    const CleanResult r = clean(g.measured, o);
    EXPECT_TRUE(r.report.stabilized);
    EXPECT_EQ(r.report.stable.size(), g.stable.size());
    EXPECT_EQ(r.report.stabilize.jig_frames, 500);
    EXPECT_GT(r.report.head_residual_rms_mm, 0);
    EXPECT_LT(r.report.head_residual_rms_mm, 0.3);
    EXPECT_NE(clean_report_json(r.report).find("head_markers_residual_rms_mm"), std::string::npos);
}

TEST(CleanBadInput, EmptyTakeAndNoValidSamples) {
    Take empty;
    empty.layout = MarkerLayout::from_names({"a", "b"});
    empty.rate_hz = 100;
    EXPECT_THROW(clean(empty, CleanOptions{}), Error);
    Take dark = empty;
    for (int t = 0; t < 20; ++t) dark.frames.emplace_back(2);
    try {
        clean(dark, CleanOptions{});
        FAIL() << "expected an error";
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("no valid sample"), std::string::npos) << e.what();
    }
}

TEST(CleanBadInput, NanCoordinatesAreOcclusion) {
    GroundTruthOptions go;
    go.frames = 200;
    GroundTruth g = make_ground_truth(go);
    g.measured.frames[50].P(g.face[0], 0) = std::nan("");
    g.measured.frames[51].P(g.face[0], 2) = std::numeric_limits<double>::infinity();
    const CleanResult r = clean(g.measured, CleanOptions{});
    EXPECT_EQ(r.report.nan_samples, 2);
    ASSERT_FALSE(r.report.warnings.empty());
    EXPECT_NE(r.report.warnings[0].find("NaN"), std::string::npos);
    for (const auto& f : r.take.frames)
        for (int i = 0; i < f.size(); ++i)
            if (f.valid(i)) {
                EXPECT_TRUE(f.P.row(i).allFinite());
            }
    EXPECT_EQ(r.take.frames[50].state[static_cast<size_t>(g.face[0])], SampleState::Filled);
}

TEST(CleanBadInput, AllJigOccludedAndUnknownJigNames) {
    GroundTruthOptions go;
    go.frames = 100;
    GroundTruth g = make_ground_truth(go);
    for (auto& f : g.measured.frames)
        for (int i : g.jig) f.state[static_cast<size_t>(i)] = SampleState::Occluded;
    CleanOptions o;
    o.stabilize = true;
    try {
        clean(g.measured, o);
        FAIL() << "expected an error";
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("jig"), std::string::npos) << e.what();
    }
    o.jig_names = {"root-1", "nosuch", "root-3"};
    try {
        clean(g.measured, o);
        FAIL() << "expected a usage error";
    } catch (const UsageError& e) {
        EXPECT_NE(std::string(e.what()).find("nosuch"), std::string::npos) << e.what();
    }
}

TEST(CleanBadInput, LayoutNamingMissingMarkers) {
    GroundTruthOptions go;
    go.frames = 50;
    GroundTruth g = make_ground_truth(go);
    Take t = g.measured;
    for (int i = 0; i < t.marker_count(); ++i) t.layout[i].group = MarkerGroup::Other;
    MarkerLayout layout({{"root-1", MarkerGroup::Jig, {}}, {"ghost", MarkerGroup::Jig, {}}, {"face1", MarkerGroup::LipUpper, {}}});
    const auto missing = apply_layout(t, layout);
    ASSERT_EQ(missing.size(), 1u);
    EXPECT_EQ(missing[0], "ghost");
    EXPECT_EQ(t.layout[*t.layout.index_of("face1")].group, MarkerGroup::LipUpper);
    // One jig marker from the layout is not enough to stabilise: a clear usage error.
    CleanOptions o;
    o.stabilize = true;
    EXPECT_EQ(resolve_jig_rows(t, {}, nullptr).size(), 1u);
    try {
        clean(t, o);
        FAIL() << "expected a usage error";
    } catch (const UsageError& e) {
        EXPECT_NE(std::string(e.what()).find("3 jig markers"), std::string::npos) << e.what();
    }
}

}  // namespace
}  // namespace mofrag::clean

// ---- real data and the command line ---------------------------------------------------

#include "replay/c3d.h"
#include "tests/support/test_support.h"

namespace mofrag::clean {
namespace {

TEST(CleanRealData, FacialSingTakeCleansAndStabilizes) {
    MOFRAG_SHARED_DATA_OR_SKIP(path, "c3d/sample_29__Facial-Sing.c3d");
    const Take take = replay::read_c3d(path);
    ASSERT_EQ(take.marker_count(), 38);
    CleanOptions o;
    o.stabilize = true;
    const CleanResult r = clean(take, o);
    EXPECT_EQ(r.report.jig_source, "names");
    EXPECT_EQ(r.report.jig.size(), 6u);
    EXPECT_GT(r.report.gaps_found, 0);
    EXPECT_GT(r.report.gaps_filled, 0);
    EXPECT_GT(r.report.stabilize.jig_frames, 0.9 * static_cast<double>(take.frame_count()));
    std::cout << "[ measure  ] sample_29: " << r.report.gaps_filled << "/" << r.report.gaps_found << " gaps filled, "
              << r.report.rejected << " outliers, rigid-fit RMS mean " << r.report.stabilize.rms_mean_mm
              << " mm, head markers residual " << r.report.head_residual_rms_mm << " mm RMS\n";
    // A rigid jig stays put in head space: its residual is a small fraction of how far the
    // jig markers move in capture space.
    double ss = 0;
    long n = 0;
    for (const std::string& name : r.report.jig) {
        const int m = *take.layout.index_of(name);
        Eigen::RowVector3d mean = Eigen::RowVector3d::Zero();
        int c = 0;
        for (const auto& f : take.frames)
            if (f.valid(m)) {
                mean += f.P.row(m);
                ++c;
            }
        mean /= std::max(1, c);
        for (const auto& f : take.frames)
            if (f.valid(m)) {
                ss += (f.P.row(m) - mean).squaredNorm();
                ++n;
            }
    }
    const double motion = std::sqrt(ss / std::max(1L, n));
    std::cout << "[ measure  ] sample_29 jig motion in capture space " << motion << " mm RMS\n";
    EXPECT_LT(r.report.head_residual_rms_mm, 0.1 * motion);
    EXPECT_LT(r.report.head_residual_rms_mm, 2.0);
    for (size_t t = 0; t < take.frames.size(); ++t)
        for (int i = 0; i < take.marker_count(); ++i)
            if (!take.frames[t].valid(i) && r.take.frames[t].valid(i)) {
                ASSERT_EQ(r.take.frames[t].state[static_cast<size_t>(i)], SampleState::Filled);
            }
}

TEST(CleanCli, CleanWritesTakeAndJson) {
    MOFRAG_SHARED_DATA_OR_SKIP(path, "c3d/sample_29__Facial-Sing.c3d");
    const auto dir = test::temp_dir("clean");
    const std::string bin = test::mofrag_binary().string();
    const auto out = dir / "out.c3d";
    auto r = test::run_command(bin + " clean '" + path.string() + "' '" + out.string() + "' --stabilize --json");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_NE(r.out.find("\"head_markers_residual_rms_mm\""), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("\"per_marker\""), std::string::npos);
    EXPECT_NE(r.out.find("\"not_filled\""), std::string::npos);
    const Take back = replay::read_c3d(out);
    EXPECT_EQ(back.marker_count(), 38);
    EXPECT_EQ(back.layout.names(), replay::read_c3d(path).layout.names());

    // Bad input: clear one-line messages and the documented exit codes.
    r = test::run_command(bin + " clean '" + path.string() + "' '" + out.string() + "' --jig nosuch,root-1");
    EXPECT_EQ(r.exit_code, 2);
    EXPECT_NE(r.err.find("nosuch"), std::string::npos) << r.err;
    r = test::run_command(bin + " clean '" + path.string() + "' '" + out.string() + "' --exclude nosuch");
    EXPECT_EQ(r.exit_code, 2);
    EXPECT_NE(r.err.find("nosuch"), std::string::npos) << r.err;
    r = test::run_command(bin + " clean '" + path.string() + "' '" + out.string() + "' --min-coverage 1.5");
    EXPECT_EQ(r.exit_code, 2);
    EXPECT_NE(r.err.find("min_coverage"), std::string::npos) << r.err;
    r = test::run_command(bin + " clean '" + path.string() + "' '" + out.string() + "' --filter median");
    EXPECT_EQ(r.exit_code, 2);
    EXPECT_NE(r.err.find("--filter"), std::string::npos) << r.err;
    r = test::run_command(bin + " clean '" + (dir / "missing.c3d").string() + "' '" + out.string() + "'");
    EXPECT_EQ(r.exit_code, 1);
    EXPECT_NE(r.err.find("missing.c3d"), std::string::npos) << r.err;
}

}  // namespace
}  // namespace mofrag::clean
