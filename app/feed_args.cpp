#include "app/feed_args.h"

#include <tuple>

#include "core/error.h"

namespace mofrag::app {

void add_feed_options(CLI::App* sub, FeedArgs& f) {
    sub->add_option("--feed", f.feed, "HOST[:PORT] (port default 801)")->required();
    sub->add_option("--mode", f.mode, "push, pull or prefetch")->capture_default_str();
    auto* frames = sub->add_option("--frames", f.frames, "stop after N frames");
    sub->add_option("--seconds", f.seconds, "stop after S seconds")->excludes(frames);
    sub->add_option("--idle", f.idle_s, "stop when no frame came for S seconds (0: never)")->capture_default_str();
    sub->add_option("--feed-timeout", f.feed_timeout_s,
                    "give up (exit 1) when no feed answers within S seconds of starting (0: keep trying)")
        ->capture_default_str();
}

capture::ClientOptions client_options(const FeedArgs& f, double next_timeout_s) {
    capture::ClientOptions o;
    std::tie(o.host, o.port) = capture::parse_feed_address(f.feed);
    const auto mode = capture::mode_from_name(f.mode);
    if (!mode) throw UsageError("--mode must be push, pull or prefetch");
    o.mode = *mode;
    if (f.frames < 0 || f.seconds < 0 || f.idle_s < 0) throw UsageError("--frames, --seconds and --idle must be ≥ 0");
    if (!(f.feed_timeout_s >= 0)) throw UsageError("--feed-timeout must be ≥ 0 s");
    o.next_timeout_s = next_timeout_s;
    o.feed_timeout_s = f.feed_timeout_s;
    std::string why;
    if (!o.valid(&why)) throw UsageError(why);
    return o;
}

}  // namespace mofrag::app
