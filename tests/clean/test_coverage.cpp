// Gap filling only where a marker has the data to support it: a ghost seen in a few frames
// is not filled, markers the user excludes are not filled, normal markers still are.
#include <gtest/gtest.h>

#include <cmath>

#include "clean/clean.h"
#include "core/error.h"
#include "replay/c3d.h"
#include "tests/clean/ground_truth.h"

namespace mofrag::clean {
namespace {

using test::GroundTruth;
using test::GroundTruthOptions;
using test::make_ground_truth;

/// A copy of `take` with one more marker, `name`, visible (Measured) at `positions[t]` in the
/// frames where `visible[t]` is set and occluded elsewhere.
Take with_extra_marker(const Take& take, const std::string& name, const std::vector<char>& visible,
                       const std::vector<Eigen::Vector3d>& positions) {
    std::vector<MarkerInfo> infos;
    for (int i = 0; i < take.marker_count(); ++i) infos.push_back(take.layout[i]);
    infos.push_back({name, MarkerGroup::Other, {}});
    Take out = take;
    out.layout = MarkerLayout(infos);
    const int M = take.marker_count();
    for (size_t t = 0; t < take.frames.size(); ++t) {
        const MarkerFrame& f = take.frames[t];
        MarkerFrame g(M + 1);
        g.index = f.index;
        g.source_time_s = f.source_time_s;
        g.receive_time_s = f.receive_time_s;
        g.P.topRows(M) = f.P;
        for (int i = 0; i < M; ++i) g.state[static_cast<size_t>(i)] = f.state[static_cast<size_t>(i)];
        g.residual.head(M) = f.residual;
        if (visible[t]) g.set(M, positions[t]);
        out.frames[t] = std::move(g);
    }
    return out;
}

struct GhostTake {
    GroundTruth g;
    Take take;
    int ghost = 0;      // row of the ghost
    int neighbour = 0;  // row of the marker whose path it sits on
};

/// 3000 frames of the generated face (two short gaps per face marker) plus a ghost marker
/// seen in 35 frames — seven bursts of five frames, 35 frames apart, so every gap between
/// bursts is well under max_gap — 2 mm from the path of face marker 1.
GhostTake ghost_take() {
    GroundTruthOptions go;
    go.frames = 3000;
    go.face_markers = 10;  // enough donors for the PCA fill; fewer keeps the test quick
    go.gaps_per_marker = 2;
    go.gap_min = 3;
    go.gap_max = 20;
    GhostTake gt;
    gt.g = make_ground_truth(go);
    gt.neighbour = gt.g.face[0];
    std::vector<char> visible(static_cast<size_t>(go.frames), 0);
    std::vector<Eigen::Vector3d> pos(static_cast<size_t>(go.frames), Eigen::Vector3d::Zero());
    int seen = 0;
    for (int burst = 0; burst < 7; ++burst)
        for (int k = 0; k < 5; ++k) {
            const size_t t = static_cast<size_t>(1200 + 40 * burst + k);
            visible[t] = 1;
            pos[t] = gt.g.truth.frames[t].P.row(gt.neighbour).transpose() + Eigen::Vector3d(2, 0, 0);
            ++seen;
        }
    EXPECT_EQ(seen, 35);
    gt.take = with_extra_marker(gt.g.measured, "ghost", visible, pos);
    gt.ghost = gt.take.marker_count() - 1;
    return gt;
}

int samples_in_state(const Take& take, int marker, SampleState s) {
    int n = 0;
    for (const auto& f : take.frames) n += f.state[static_cast<size_t>(marker)] == s;
    return n;
}

// The ghost keeps its gaps; a normal marker's short gaps are filled, close to the truth; the
// report names the ghost.
TEST(CleanCoverage, GhostInFewFramesIsNotFilled) {
    const GhostTake gt = ghost_take();
    const CleanResult r = clean(gt.take, CleanOptions{});
    EXPECT_EQ(samples_in_state(r.take, gt.ghost, SampleState::Filled), 0);
    for (const auto& f : r.take.frames) {
        if (!f.valid(gt.ghost)) {
            EXPECT_EQ(f.state[static_cast<size_t>(gt.ghost)], SampleState::Occluded);
        }
    }

    const int normal = gt.g.face[1];
    int missing = 0;
    for (const auto& f : gt.take.frames) missing += !f.valid(normal);
    ASSERT_GT(missing, 0);
    double se = 0;
    int filled = 0;
    for (size_t t = 0; t < gt.take.frames.size(); ++t) {
        if (gt.take.frames[t].valid(normal)) continue;
        ASSERT_EQ(r.take.frames[t].state[static_cast<size_t>(normal)], SampleState::Filled) << "frame " << t;
        se += (r.take.frames[t].P.row(normal) - gt.g.truth.frames[t].P.row(normal)).squaredNorm();
        ++filled;
    }
    EXPECT_EQ(filled, missing);
    EXPECT_LT(std::sqrt(se / filled), 1.5);  // mm; noise 0.3 mm, face motion ±4 mm

    // The report says which markers were left alone and why; a warning names the ghost.
    const MarkerFillStats& fs = r.report.per_marker[static_cast<size_t>(gt.ghost)].fill;
    EXPECT_EQ(fs.skipped, FillSkip::LowCoverage);
    EXPECT_NEAR(fs.coverage, 35.0 / 3000, 5.0 / 3000);  // the gate may reject a sample or two
    EXPECT_EQ(fs.gaps_filled, 0);
    EXPECT_GT(fs.gaps_found, 0);
    ASSERT_EQ(r.report.not_filled.size(), 1u);
    EXPECT_EQ(r.report.not_filled[0], "ghost");
    bool warned = false;
    for (const auto& w : r.report.warnings) warned |= w.find("ghost") != std::string::npos;
    EXPECT_TRUE(warned);
    const std::string json = clean_report_json(r.report);
    EXPECT_NE(json.find("\"not_filled\""), std::string::npos);
    EXPECT_NE(json.find("\"reason\": \"coverage\""), std::string::npos) << json.substr(json.size() - 600);
}

// What clean filled is still filled after the cleaned take is written and read back as C3D,
// and nothing it measured turns into a fill.
TEST(CleanCoverage, FillsSurviveTheWrittenC3d) {
    const GhostTake gt = ghost_take();
    const CleanResult r = clean(gt.take, CleanOptions{});
    replay::C3dReadOptions quiet;
    quiet.warn = [](const std::string&) {};
    const Take back = replay::read_c3d_bytes(replay::write_c3d_bytes(r.take), "cleaned.c3d", quiet);
    ASSERT_EQ(back.frame_count(), r.take.frame_count());
    int filled = 0, mismatched = 0;
    for (size_t t = 0; t < r.take.frames.size(); ++t)
        for (int i = 0; i < r.take.marker_count(); ++i) {
            const SampleState a = r.take.frames[t].state[static_cast<size_t>(i)];
            const SampleState b = back.frames[t].state[static_cast<size_t>(i)];
            filled += a == SampleState::Filled;
            const SampleState want = a == SampleState::Rejected ? SampleState::Occluded
                                     : a == SampleState::Predicted ? SampleState::Filled
                                                                   : a;
            mismatched += b != want;
        }
    EXPECT_GT(filled, 0);
    EXPECT_EQ(mismatched, 0);
}

// min_coverage 0 fills every marker: the ghost's gaps between bursts are filled (what the
// default prevents), and they are filled onto the neighbour's path.
TEST(CleanCoverage, ZeroCoverageFillsTheGhost) {
    const GhostTake gt = ghost_take();
    CleanOptions o;
    o.fill.min_coverage = 0;
    const CleanResult r = clean(gt.take, o);
    EXPECT_GT(samples_in_state(r.take, gt.ghost, SampleState::Filled), 100);
    EXPECT_EQ(r.report.per_marker[static_cast<size_t>(gt.ghost)].fill.skipped, FillSkip::None);
}

// An excluded marker is never filled though its coverage is high, is no PCA donor, and is
// reported; its measured samples stay.
TEST(CleanCoverage, ExcludedMarkerIsNotFilled) {
    const GhostTake gt = ghost_take();
    const int m = gt.g.face[2];
    CleanOptions o;
    o.exclude_names = {gt.take.layout[m].name};
    const CleanResult r = clean(gt.take, o);
    int missing = 0, measured = 0;
    for (const auto& f : gt.take.frames) {
        missing += !f.valid(m);
        measured += f.valid(m);
    }
    ASSERT_GT(missing, 0);
    EXPECT_EQ(samples_in_state(r.take, m, SampleState::Filled), 0);
    EXPECT_GE(samples_in_state(r.take, m, SampleState::Measured), measured - 20);  // less what the gate rejects
    const MarkerFillStats& fs = r.report.per_marker[static_cast<size_t>(m)].fill;
    EXPECT_EQ(fs.skipped, FillSkip::Excluded);
    EXPECT_GT(fs.coverage, 0.9);
    ASSERT_EQ(r.report.not_filled.size(), 2u);  // the excluded marker and the ghost, in row order
    EXPECT_EQ(r.report.not_filled[0], gt.take.layout[m].name);
    EXPECT_EQ(r.report.not_filled[1], "ghost");
    EXPECT_NE(clean_report_json(r.report).find("\"reason\": \"excluded\""), std::string::npos);
    // Other markers are still filled.
    EXPECT_GT(r.report.gaps_filled, 0);

    o.exclude_names = {"nosuch"};
    try {
        clean(gt.take, o);
        FAIL() << "expected a usage error";
    } catch (const UsageError& e) {
        EXPECT_NE(std::string(e.what()).find("nosuch"), std::string::npos) << e.what();
    }
}

TEST(CleanCoverage, OptionsCheckTheCoverage) {
    GapFillOptions o;
    std::string why;
    o.min_coverage = 1.5;
    EXPECT_FALSE(o.valid(&why));
    EXPECT_NE(why.find("min_coverage"), std::string::npos);
    o.min_coverage = -0.1;
    EXPECT_FALSE(o.valid(&why));
    o.min_coverage = 1;
    EXPECT_TRUE(o.valid(&why));
}

}  // namespace
}  // namespace mofrag::clean
