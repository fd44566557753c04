#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <fstream>

#include "core/error.h"
#include "synth/corpus_io.h"
#include "tests/support/test_support.h"

using namespace mofrag;
using namespace mofrag::synth;

namespace {

// Four jig markers and a moving lip marker in a head frame, mm.
const std::vector<Eigen::Vector3d> kJig = {{0, 100, 80}, {60, 90, 60}, {-60, 90, 60}, {0, 130, 40}};

Take take_in(const Eigen::Isometry3d& pose, int frames) {
    Take t;
    t.layout = MarkerLayout::from_names({"J0", "J1", "J2", "J3", "LIP"});
    t.rate_hz = 100;
    for (int n = 0; n < frames; ++n) {
        MarkerFrame f(5);
        for (int i = 0; i < 4; ++i) f.set(i, pose * kJig[static_cast<size_t>(i)]);
        f.set(4, pose * Eigen::Vector3d(0, -40 - 5 * std::sin(0.2 * n), 90));
        if (n % 7 == 3) f.state[1] = SampleState::Occluded;  // occlusion must not bias the means
        t.frames.push_back(f);
    }
    return t;
}

std::map<std::string, Eigen::Vector3d> jig_reference() {
    std::map<std::string, Eigen::Vector3d> r;
    for (int i = 0; i < 4; ++i) r["J" + std::to_string(i)] = kJig[static_cast<size_t>(i)];
    return r;
}

}  // namespace

TEST(CorpusIo, AlignToReferenceUndoesAKnownRigidMove) {
    Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
    pose.rotate(Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, -0.5).normalized()));
    pose.pretranslate(Eigen::Vector3d(12, -7, 30));
    Take moved = take_in(pose, 40);
    const Take home = take_in(Eigen::Isometry3d::Identity(), 40);
    const auto rms = align_to_reference(moved, jig_reference());
    ASSERT_TRUE(rms);
    EXPECT_LT(*rms, 1e-9);
    for (size_t n = 0; n < moved.frames.size(); ++n)
        for (int i = 0; i < 5; ++i)
            if (home.frames[n].valid(i)) {
                EXPECT_LT((moved.frames[n].P.row(i) - home.frames[n].P.row(i)).norm(), 1e-9);
            }
}

TEST(CorpusIo, AlignToReferenceNeedsThreeNonCollinearMarkers) {
    Take t = take_in(Eigen::Isometry3d(Eigen::Translation3d(1, 2, 3)), 10);
    const Take before = t;
    auto two = jig_reference();
    two.erase("J2");
    two.erase("J3");
    EXPECT_FALSE(align_to_reference(t, two));
    std::map<std::string, Eigen::Vector3d> line = {{"J0", {0, 0, 0}}, {"J1", {1, 0, 0}}, {"J2", {2, 0, 0}}};
    Take collinear = t;
    for (auto& f : collinear.frames)
        for (int i = 0; i < 3; ++i) f.P.row(i) = Eigen::RowVector3d(i, 0, 0);
    const Take collinear_before = collinear;
    EXPECT_FALSE(align_to_reference(collinear, line));
    EXPECT_EQ(collinear.frames[0].P, collinear_before.frames[0].P);
    EXPECT_EQ(t.frames[0].P, before.frames[0].P);
    // Names the take lacks are ignored.
    auto extra = jig_reference();
    extra["NOPE"] = Eigen::Vector3d(1, 1, 1);
    EXPECT_TRUE(align_to_reference(t, extra));
}

TEST(CorpusIo, DeclaredJigPositionsComeFromTheManifest) {
    const auto dir = test::temp_dir("manifest");
    EXPECT_TRUE(declared_jig_positions(dir).empty());  // no manifest: nothing declared
    {
        std::ofstream m(dir / "manifest.json");
        m << R"({"layout": {"markers": [{"name": "LIP", "group": "lip_upper", "vertex": 3},
                                        {"name": "J0", "group": "jig", "rest_mm": [1.5, -2, 300]}]}})";
    }
    const auto d = declared_jig_positions(dir);
    ASSERT_EQ(d.size(), 1u);
    EXPECT_EQ(d.at("J0"), Eigen::Vector3d(1.5, -2, 300));
    {
        std::ofstream m(dir / "manifest.json");
        m << R"({"layout": {"markers": [{"name": "J0", "rest_mm": [1, 2]}]}})";
    }
    EXPECT_THROW(declared_jig_positions(dir), FormatError);
    {
        std::ofstream m(dir / "manifest.json");
        m << "{ not json";
    }
    EXPECT_THROW(declared_jig_positions(dir), FormatError);
}
