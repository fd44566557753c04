// The one rule for what a take command does to a recording's switch (record, view --feed and
// session all follow it).
#include <gtest/gtest.h>

#include "core/take_command.h"

namespace mofrag {
namespace {

TEST(TakeCommand, StartStopAndToggleSwitchTheRecordingTheOthersLeaveIt) {
    for (const bool recording : {false, true}) {
        EXPECT_EQ(recording_after(TakeCommand::start, recording), std::optional<bool>(true));
        EXPECT_EQ(recording_after(TakeCommand::stop, recording), std::optional<bool>(false));
        EXPECT_EQ(recording_after(TakeCommand::toggle, recording), std::optional<bool>(!recording));
        for (const TakeCommand c : {TakeCommand::mark, TakeCommand::next, TakeCommand::retake, TakeCommand::skip})
            EXPECT_EQ(recording_after(c, recording), std::nullopt);
    }
}

}  // namespace
}  // namespace mofrag
