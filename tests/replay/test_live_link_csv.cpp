// Live Link Face CSV: written as the app records it, read back (any column order), bad input.
#include <gtest/gtest.h>

#include "core/error.h"
#include "replay/live_link_csv.h"
#include "tests/support/test_support.h"

using namespace mofrag;
using namespace mofrag::replay;
namespace fs = std::filesystem;

namespace {

TEST(LiveLinkCsv, WrittenAsTheAppRecordsAndReadBack) {
    const fs::path dir = test::temp_dir("llcsv");
    std::vector<FaceWeights> frames(3);
    for (int f = 0; f < 3; ++f) {
        frames[static_cast<size_t>(f)].time_s = 3661.0 + f / 60.0;  // 01:01:01, frames 0..2 at 60 Hz
        frames[static_cast<size_t>(f)].shapes[17] = 0.25f * static_cast<float>(f);  // JawOpen
        frames[static_cast<size_t>(f)].head_ypr_rad = {0.01 * f, -0.02, 0.03};
    }
    write_live_link_csv(dir / "take.csv", frames, 60);
    const std::string text = test::read_file(dir / "take.csv");
    EXPECT_EQ(text.rfind("Timecode,BlendShapeCount,EyeBlinkLeft,EyeLookDownLeft,", 0), 0u) << text.substr(0, 80);
    EXPECT_NE(text.find(",TongueOut,HeadYaw,HeadPitch,HeadRoll,LeftEyeYaw,"), std::string::npos);
    EXPECT_NE(text.find("\n01:01:01:02.000,61,"), std::string::npos) << text;
    EXPECT_FALSE(fs::exists(dir / "take.csv.tmp"));
    const auto back = read_live_link_csv(dir / "take.csv", 60);
    ASSERT_EQ(back.size(), 3u);
    EXPECT_NEAR(back[2].time_s, 2.0 / 60.0, 1e-6);
    EXPECT_FLOAT_EQ(back[2].shapes[17], 0.5f);
    EXPECT_NEAR(back[1].head_ypr_rad[0], 0.01, 1e-6);
    EXPECT_NEAR(back[1].head_ypr_rad[2], 0.03, 1e-6);
}

TEST(LiveLinkCsv, ColumnsAreFoundByNameInAnyOrder) {
    const fs::path dir = test::temp_dir("llcsv_order");
    test::write_file(dir / "t.csv", "JawOpen,Timecode,HeadRoll,Extra\n0.5,00:00:00:00.000,0.2,9\n0.75,00:00:00:01.500,0.1,9\n");
    const auto w = read_live_link_csv(dir / "t.csv", 30);
    ASSERT_EQ(w.size(), 2u);
    EXPECT_FLOAT_EQ(w[1].shapes[17], 0.75f);
    EXPECT_NEAR(w[1].time_s, 1.5 / 30, 1e-9);
    EXPECT_NEAR(w[0].head_ypr_rad[2], 0.2, 1e-9);
}

TEST(LiveLinkCsv, BadInputIsOneLineNamingTheLine) {
    const fs::path dir = test::temp_dir("llcsv_bad");
    test::write_file(dir / "none.csv", "a,b\n1,2\n");
    test::write_file(dir / "num.csv", "Timecode,JawOpen\n00:00:00:00.000,0.1\n00:00:00:01.000,wide\n");
    test::write_file(dir / "tc.csv", "Timecode,JawOpen\nnoon,0.1\n");
    test::write_file(dir / "short.csv", "Timecode,JawOpen\n00:00:00:00.000\n");
    auto message = [](const fs::path& p) {
        try {
            read_live_link_csv(p, 60);
        } catch (const FormatError& e) {
            return std::string(e.what());
        }
        return std::string("no error");
    };
    EXPECT_NE(message(dir / "none.csv").find("no Timecode column"), std::string::npos);
    EXPECT_NE(message(dir / "num.csv").find("line 3: JawOpen is 'wide'"), std::string::npos) << message(dir / "num.csv");
    EXPECT_NE(message(dir / "tc.csv").find("line 2: timecode 'noon'"), std::string::npos);
    EXPECT_NE(message(dir / "short.csv").find("line 2: 1 cells"), std::string::npos);
    EXPECT_THROW(read_live_link_csv(dir / "absent.csv", 60), IoError);
}

}  // namespace
