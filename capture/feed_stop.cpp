#include "capture/feed_stop.h"

#include <csignal>

namespace mofrag::capture {

namespace {
volatile std::sig_atomic_t g_stop = 0;
extern "C" void on_stop_signal(int) { g_stop = 1; }
}  // namespace

void install_stop_signals() {
    struct sigaction sa {};
    sa.sa_handler = on_stop_signal;
    sigemptyset(&sa.sa_mask);
    sigaction(SIGINT, &sa, nullptr);
    sigaction(SIGTERM, &sa, nullptr);
    std::signal(SIGPIPE, SIG_IGN);
    // Past a file size limit, write(2) then fails with EFBIG and is reported, not a kill.
    std::signal(SIGXFSZ, SIG_IGN);
}

bool stop_requested() { return g_stop != 0; }

}  // namespace mofrag::capture
