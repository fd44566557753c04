#pragma once
// The viewer draws core's published states (core/view_state.h).
#include "core/view_state.h"

namespace mofrag::viewer {
using mofrag::FeedStats;
using mofrag::ViewController;
using mofrag::ViewState;
}  // namespace mofrag::viewer
