#pragma once
// Options shared by the feed clients (`monitor`, `record`).
#include <CLI/CLI.hpp>
#include <cstdint>
#include <string>

#include "capture/vicon_client.h"

namespace mofrag::app {

struct FeedArgs {
    std::string feed;            ///< HOST[:PORT]
    std::string mode = "push";   ///< push, pull or prefetch
    std::int64_t frames = 0;     ///< stop after N frames (0: no limit)
    double seconds = 0;          ///< stop after S seconds (0: no limit)
    double idle_s = 0;           ///< stop when no frame came for S seconds (0: never)
    double feed_timeout_s = 2;   ///< give up when no feed answers within S seconds (0: never)
};

/// Adds --feed, --mode, --frames, --seconds (exclusive with --frames), --idle and
/// --feed-timeout to `sub`.
void add_feed_options(CLI::App* sub, FeedArgs& f);
/// Client options for `f`, validated; throws UsageError on a bad combination.
capture::ClientOptions client_options(const FeedArgs& f, double next_timeout_s);

}  // namespace mofrag::app
