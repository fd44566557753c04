#include "capture/recorder.h"

#include <cmath>

#include "core/error.h"

namespace mofrag::capture {

bool RecorderOptions::valid(std::string* why) const {
    if (!(flush_every_s > 0 && flush_every_s <= 1.0)) {
        if (why) *why = "flush interval must be in (0, 1] s (frames older than 1 s must be on disk)";
        return false;
    }
    if (max_gap_frames < 0) {
        if (why) *why = "max gap must be ≥ 0 frames";
        return false;
    }
    return true;
}

Recorder::Recorder(std::filesystem::path path, RecorderOptions options)
    : path_(std::move(path)), options_(options) {
    std::string why;
    if (!options_.valid(&why)) throw UsageError(why);
}

void Recorder::append(const MarkerFrame& frame, const MarkerLayout& layout, double rate_hz) {
    if (!writer_.is_open()) {
        if (!(rate_hz > 0) || !std::isfinite(rate_hz)) rate_hz = 100;  // unknown: keep the data anyway
        markers_ = layout.size();
        writer_.open(path_, layout, rate_hz, frame.timecode, frame.index);
        next_index_ = frame.index;
        scratch_ = MarkerFrame(markers_);
    }
    if (frame.index < next_index_) {
        ++stats_.skipped;  // never duplicated: the slot is already on disk
        return;
    }
    const std::int64_t gap = frame.index - next_index_;
    if (gap > options_.max_gap_frames) {
        stats_.unfilled += gap;
    } else {
        // Frames never received are written occluded at their own frame number.
        MarkerFrame empty(markers_);
        for (std::int64_t i = 0; i < gap; ++i) {
            empty.index = next_index_ + i;
            writer_.append(empty);
            ++stats_.gap_frames;
            ++stats_.frames;
        }
    }
    next_index_ = frame.index + 1;
    if (frame.size() == markers_) {
        writer_.append(frame);
    } else {
        // The feed's layout grew (new markers appended): keep the rows the file has.
        scratch_.index = frame.index;
        scratch_.timecode = frame.timecode;
        for (int i = 0; i < markers_; ++i) {
            if (i < frame.size()) {
                scratch_.P.row(i) = frame.P.row(i);
                scratch_.state[static_cast<std::size_t>(i)] = frame.state[static_cast<std::size_t>(i)];
                scratch_.residual(i) = frame.residual.size() > i ? frame.residual(i) : 0.f;
            } else {
                scratch_.state[static_cast<std::size_t>(i)] = SampleState::Occluded;
            }
        }
        writer_.append(scratch_);
    }
    ++stats_.received;
    ++stats_.frames;
}

void Recorder::tick(double now_s) {
    if (!writer_.is_open()) return;
    if (last_flush_s_ < 0 || now_s - last_flush_s_ >= options_.flush_every_s) {
        writer_.flush();
        last_flush_s_ = now_s;
    }
}

void Recorder::close() {
    if (writer_.is_open()) writer_.close();
}

}  // namespace mofrag::capture
