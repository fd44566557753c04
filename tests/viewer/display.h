#pragma once
// Makes sure a display exists for the GL tests: uses $DISPLAY (xvfb-run -a sets it), else
// starts a private Xvfb for the test process, else the tests skip with the reason.
#include <string>

namespace mofrag::test {

/// True when an X display is usable; on false `why` says why (for GTEST_SKIP).
bool ensure_display(std::string* why);

}  // namespace mofrag::test

#define MOFRAG_DISPLAY_OR_SKIP()                                        \
    do {                                                                \
        std::string why_no_display;                                     \
        if (!::mofrag::test::ensure_display(&why_no_display))           \
            GTEST_SKIP() << "no display for OpenGL: " << why_no_display; \
    } while (0)
