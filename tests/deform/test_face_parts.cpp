// Non-skin parts of a face mesh. Ground truth is the construction of the generated mesh
// (tests/deform/face_parts_mesh.h): which vertex rows are the teeth and the eye is known.
#include <gtest/gtest.h>

#include <algorithm>

#include "deform/face_binding.h"
#include "deform/face_parts.h"
#include "tests/deform/face_parts_mesh.h"

using namespace mofrag;
using namespace mofrag::deform;

namespace {

const RigidPart* part_named(const std::vector<RigidPart>& parts, const std::string& name) {
    for (const RigidPart& p : parts)
        if (p.name == name) return &p;
    return nullptr;
}

}  // namespace

TEST(FaceParts, FollowsNames) {
    for (auto f : {RigidPart::Follows::head, RigidPart::Follows::jaw, RigidPart::Follows::skin})
        EXPECT_EQ(follows_from_name(follows_name(f)), f);
    EXPECT_FALSE(follows_from_name("neck"));
}

TEST(FaceParts, SeparateNamedComponentsOfAGeneratedFace) {
    const test::PartsFace p = test::parts_face(true);
    const std::vector<RigidPart> parts = find_rigid_parts(p.face.mesh, p.face.rest);
    ASSERT_EQ(parts.size(), 3u);
    const RigidPart* upper = part_named(parts, "teeth upper");
    const RigidPart* lower = part_named(parts, "teeth lower");
    const RigidPart* eye = part_named(parts, "eye_left");
    ASSERT_TRUE(upper && lower && eye);
    EXPECT_EQ(upper->vertices, p.upper_teeth);
    EXPECT_EQ(upper->follows, RigidPart::Follows::head);
    EXPECT_EQ(lower->vertices, p.lower_teeth);
    EXPECT_EQ(lower->follows, RigidPart::Follows::jaw);
    EXPECT_EQ(eye->vertices, p.eye);
    EXPECT_EQ(eye->follows, RigidPart::Follows::head);
}

TEST(FaceParts, UnnamedComponentsWithoutMarkersFollowTheHead) {
    const test::PartsFace p = test::parts_face(false);
    const std::vector<RigidPart> parts = find_rigid_parts(p.face.mesh, p.face.rest);
    ASSERT_EQ(parts.size(), 3u);
    std::vector<std::vector<int>> got;
    for (const RigidPart& r : parts) {
        EXPECT_EQ(r.follows, RigidPart::Follows::head) << r.name;
        EXPECT_EQ(r.name.rfind("component ", 0), 0u) << r.name;
        got.push_back(r.vertices);
    }
    std::sort(got.begin(), got.end());
    std::vector<std::vector<int>> want = {p.upper_teeth, p.lower_teeth, p.eye};
    std::sort(want.begin(), want.end());
    EXPECT_EQ(got, want);
}

TEST(FaceParts, OneSkinSurfaceHasNoParts) {
    const test::SyntheticFace f = test::synthetic_face();
    EXPECT_TRUE(find_rigid_parts(f.mesh, f.rest).empty());
}

// A marker on an unnamed component makes it skin; a marker on a non-skin-named one does not
// (the lid marker near an eyeball lies on the lid); a non-skin-named group on the skin
// component that no marker lies on is a part (its own vertices, not the seam).
TEST(FaceParts, MarkersAndNamesDecideSkin) {
    {
        const test::PartsFace u = test::parts_face(false);
        Positions rest = u.face.rest;
        rest.conservativeResize(rest.rows() + 1, 3);
        rest.row(rest.rows() - 1) = u.face.mesh.V.row(u.lower_teeth[2]);
        const auto parts = find_rigid_parts(u.face.mesh, rest);
        ASSERT_EQ(parts.size(), 2u);
        for (const RigidPart& r : parts) EXPECT_NE(r.vertices, u.lower_teeth);
    }
    test::PartsFace p = test::parts_face(true);
    Positions rest = p.face.rest;
    rest.conservativeResize(rest.rows() + 1, 3);
    rest.row(rest.rows() - 1) = p.face.mesh.V.row(p.eye[4]);  // the eyeball's front
    auto parts = find_rigid_parts(p.face.mesh, rest);
    ASSERT_EQ(parts.size(), 3u);
    ASSERT_TRUE(part_named(parts, "eye_left"));
    EXPECT_EQ(part_named(parts, "eye_left")->vertices, p.eye);

    // Faces of the cap's corner x < -50, y > 50 mm named "gums"; no marker near it.
    Mesh& m = p.face.mesh;
    Positions away(0, 3);
    for (Eigen::Index k = 0; k < p.face.rest.rows(); ++k)
        if (!(p.face.rest(k, 0) < -35 && p.face.rest(k, 1) > 35)) {
            away.conservativeResize(away.rows() + 1, 3);
            away.row(away.rows() - 1) = p.face.rest.row(k);
        }
    ASSERT_LT(away.rows(), p.face.rest.rows());
    m.group_names.push_back("gums");
    const int gums = static_cast<int>(m.group_names.size()) - 1;
    std::vector<char> in_gums(static_cast<size_t>(m.vertex_count()), 0), elsewhere(in_gums);
    for (Eigen::Index f = 0; f < m.F.rows(); ++f) {
        bool corner = m.face_group[f] == 0;
        for (int c = 0; c < 3; ++c) corner = corner && m.V(m.F(f, c), 0) < -50 && m.V(m.F(f, c), 1) > 50;
        if (corner) m.face_group[f] = gums;
    }
    for (Eigen::Index f = 0; f < m.F.rows(); ++f)
        for (int c = 0; c < 3; ++c) (m.face_group[f] == gums ? in_gums : elsewhere)[static_cast<size_t>(m.F(f, c))] = 1;
    std::vector<int> want;
    for (int v = 0; v < m.vertex_count(); ++v)
        if (in_gums[static_cast<size_t>(v)] && !elsewhere[static_cast<size_t>(v)]) want.push_back(v);
    ASSERT_GT(want.size(), 10u);
    parts = find_rigid_parts(m, away);
    const RigidPart* g = part_named(parts, "gums");
    ASSERT_TRUE(g);
    EXPECT_EQ(g->vertices, want);
}

TEST(FaceParts, BindingRejectsAPartOutsideTheMesh) {
    const test::PartsFace p = test::parts_face(true);
    FaceBinding b;
    b.name = "generated";
    b.mesh = std::make_shared<const Mesh>(p.face.mesh);
    b.face = p.face.layout;
    b.rest = p.face.rest;
    std::string why;
    EXPECT_TRUE(b.valid(&why)) << why;
    b.rigid_parts.push_back(RigidPart{"teeth", {0, p.face.mesh.vertex_count()}, RigidPart::Follows::jaw});
    EXPECT_FALSE(b.valid(&why));
    EXPECT_NE(why.find("rigid part teeth"), std::string::npos) << why;
}
