#include "capture/first_frame_time.h"

namespace mofrag::capture {

void FirstFrameTime::reset() noexcept {
    first_.reset();
    time_s_.reset();
}

void FirstFrameTime::add(std::int64_t number, double receive_s, double rate_hz) noexcept {
    if (!first_) {
        first_ = number;
        time_s_ = receive_s;
        return;
    }
    if (!(rate_hz > 0) || number < *first_) return;
    const double since_first = static_cast<double>(number - *first_) / rate_hz;
    if (since_first >= window_s_) return;
    const double t = receive_s - since_first;
    if (t < *time_s_) time_s_ = t;
}

}  // namespace mofrag::capture
