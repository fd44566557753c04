#include <gtest/gtest.h>

#include <set>
#include <string>

#include "core/arkit.h"

namespace mofrag {
namespace {

TEST(Arkit, FiftyTwoDistinctShapesInLiveLinkOrder) {
    std::set<std::string_view> names(kArkitShapeNames.begin(), kArkitShapeNames.end());
    EXPECT_EQ(names.size(), 52u);
    // Anchors of the app's order: the left eye first, the jaw from 14, the tongue last.
    EXPECT_EQ(kArkitShapeNames[0], "EyeBlinkLeft");
    EXPECT_EQ(kArkitShapeNames[7], "EyeBlinkRight");
    EXPECT_EQ(kArkitShapeNames[14], "JawForward");
    EXPECT_EQ(kArkitShapeNames[17], "JawOpen");
    EXPECT_EQ(kArkitShapeNames[43], "BrowInnerUp");
    EXPECT_EQ(kArkitShapeNames[51], "TongueOut");
    EXPECT_EQ(kLiveLinkAngleNames[0], "HeadYaw");
    EXPECT_EQ(kLiveLinkAngleNames[8], "RightEyeRoll");
}

TEST(Arkit, RigNamesFindTheirShape) {
    EXPECT_EQ(arkit_shape_index("EyeBlinkLeft"), 0);
    EXPECT_EQ(arkit_shape_index("eyeBlinkLeft"), 0);
    EXPECT_EQ(arkit_shape_index("eyeBlink_L"), 0);
    EXPECT_EQ(arkit_shape_index("browDown_R"), 42);
    EXPECT_EQ(arkit_shape_index("jawOpen"), 17);
    EXPECT_EQ(arkit_shape_index("mouthSmile_L"), 23);
    EXPECT_FALSE(arkit_shape_index("cheekRaiser_L"));
    EXPECT_FALSE(arkit_shape_index(""));
    for (int i = 0; i < kArkitShapeCount; ++i)
        EXPECT_EQ(arkit_shape_index(kArkitShapeNames[static_cast<size_t>(i)]), i) << kArkitShapeNames[static_cast<size_t>(i)];
}

TEST(Arkit, LiveLinkValuesAreShapesThenHeadThenEyes) {
    FaceWeights w;
    for (int i = 0; i < kArkitShapeCount; ++i) w.shapes[static_cast<size_t>(i)] = static_cast<float>(i) / 100.f;
    w.head_ypr_rad = {0.1, 0.2, 0.3};
    w.left_eye_ypr_rad = {0.4, 0.5, 0.6};
    w.right_eye_ypr_rad = {0.7, 0.8, 0.9};
    const auto v = live_link_values(w);
    EXPECT_FLOAT_EQ(v[17], 0.17f);
    EXPECT_FLOAT_EQ(v[52], 0.1f);
    EXPECT_FLOAT_EQ(v[54], 0.3f);
    EXPECT_FLOAT_EQ(v[55], 0.4f);
    EXPECT_FLOAT_EQ(v[60], 0.9f);
}

}  // namespace
}  // namespace mofrag
