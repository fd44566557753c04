#include "core/progress.h"

#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>

namespace mofrag {

namespace {
int g_enabled = -1;  // -1: decide from the terminal
bool enabled() {
    if (g_enabled < 0) g_enabled = (isatty(2) && !std::getenv("CI")) ? 1 : 0;
    return g_enabled == 1;
}
double now_s() {
    using namespace std::chrono;
    return duration<double>(steady_clock::now().time_since_epoch()).count();
}
}  // namespace

void Progress::set_enabled(bool on) { g_enabled = on ? 1 : 0; }

Progress::Progress(std::string label, std::int64_t total) : label_(std::move(label)), total_(total) {}

Progress::~Progress() {
    if (!finished_ && done_ > 0 && enabled()) std::fputc('\n', stderr);
}

void Progress::update(std::int64_t done) {
    done_ = done;
    const double t = now_s();
    if (t - last_draw_ < 0.1 && done_ < total_) return;
    last_draw_ = t;
    draw();
}

void Progress::finish() {
    if (finished_) return;
    done_ = total_;
    draw();
    if (enabled()) std::fputc('\n', stderr);
    finished_ = true;
}

void Progress::draw() {
    if (!enabled()) return;
    const int width = 30;
    const double f = total_ > 0 ? static_cast<double>(done_) / static_cast<double>(total_) : 1.0;
    const int fill = static_cast<int>(f * width + 0.5);
    std::fprintf(stderr, "\r%-16s [", label_.c_str());
    for (int i = 0; i < width; ++i) std::fputc(i < fill ? '#' : '.', stderr);
    std::fprintf(stderr, "] %lld/%lld", static_cast<long long>(done_), static_cast<long long>(total_));
    std::fflush(stderr);
}

}  // namespace mofrag
