#include "capture/recorder.h"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <system_error>

#include "core/error.h"
#include "replay/file_write.h"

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

void check_output_writable(const std::filesystem::path& path) {
    namespace fs = std::filesystem;
    if (path.empty()) throw IoError(path, "no output file name");
    std::error_code ec;
    if (fs::is_directory(path, ec)) throw IoError(path, "is a folder, not a file");
    const fs::path dir = path.has_parent_path() ? path.parent_path() : fs::path(".");
    const auto st = fs::status(dir, ec);
    if (!fs::exists(st)) throw IoError(path, "cannot write: folder " + dir.string() + " does not exist");
    if (!fs::is_directory(st)) throw IoError(path, "cannot write: " + dir.string() + " is not a folder");
    const bool existed = fs::exists(path, ec);
    // Opening is the only test that sees permissions, read-only mounts and quotas alike.
    const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_CLOEXEC, 0644);
    if (fd < 0) throw IoError(path, std::string("cannot write: ") + std::strerror(errno));
    ::close(fd);
    if (!existed) ::unlink(path.c_str());
}

Recorder::Recorder(std::filesystem::path path, RecorderOptions options)
    : path_(std::move(path)), options_(options) {
    std::string why;
    if (!options_.valid(&why)) throw UsageError(why);
    check_output_writable(path_);
    lock_ = replay::OutputLock::acquire(path_, "take");
}

void Recorder::append(const MarkerFrame& frame, const MarkerLayout& layout, double rate_hz, bool new_segment) {
    const bool was_open = writer_.is_open();
    if (!was_open) {
        if (!(rate_hz > 0) || !std::isfinite(rate_hz)) rate_hz = 100;  // unknown: keep the data anyway
        markers_ = layout.size();
        rate_hz_ = rate_hz;
        writer_.open(path_, layout, rate_hz, frame.timecode, frame.index);
        next_index_ = frame.index;
        offset_ = 0;
        scratch_ = MarkerFrame(markers_);
        stats_.segments = 1;
        stats_.first_frame = frame.index;
        stats_.rate_hz = rate_hz;
    } else if (layout.size() > markers_) {
        // Markers new to the feed (appended to its layout): the file gets them too, occluded
        // in the frames before they appeared. A C3D has one label set, so it is rewritten once.
        writer_.widen(layout);
        markers_ = layout.size();
        scratch_ = MarkerFrame(markers_);
    }
    if (was_open && new_segment) {
        // The outage is known only by the clock: fill it at the file's rate, so the new
        // segment lands where its receive time puts it.
        const double outage = std::max(0.0, frame.receive_time_s - last_receive_s_);
        const double slots = std::round(outage * rate_hz_) - 1;
        std::int64_t fill = std::isfinite(slots) && slots > 0 ? static_cast<std::int64_t>(slots) : 0;
        if (fill > options_.max_gap_frames) {
            stats_.unfilled += fill;
            fill = 0;
        }
        MarkerFrame empty(markers_);
        for (std::int64_t i = 0; i < fill; ++i) {
            empty.index = next_index_ + i;
            writer_.append(empty);
        }
        stats_.outage_frames += fill;
        stats_.frames += fill;
        stats_.outage_s += outage;
        ++stats_.segments;
        next_index_ += fill;
        offset_ = next_index_ - frame.index;
    }
    last_receive_s_ = frame.receive_time_s;
    const std::int64_t index = frame.index + offset_;  // file frame number
    if (index < next_index_) {
        ++stats_.skipped;  // never duplicated: the slot is already on disk
        return;
    }
    const std::int64_t gap = index - next_index_;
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
    next_index_ = index + 1;
    if (frame.size() == markers_) {  // the writer stores frames in order; their index is not read
        writer_.append(frame);
    } else {
        // A frame from before the layout grew (fewer rows): the rest are occluded.
        scratch_.index = index;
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
    if (!writer_.is_open()) {
        lock_.release();
        return;
    }
    writer_.close();
    if (marks_.empty()) {
        lock_.release();  // the file is whole: another process may take it now
        return;
    }
    // The streaming writer has no room for events: the finished file is rewritten once with
    // them, through a temporary file, so the recording stays whole if that fails.
    replay::C3dReadOptions ro;
    ro.warn = [](const std::string&) {};
    Take take = replay::read_c3d(path_, ro);
    take.events.insert(take.events.end(), marks_.begin(), marks_.end());
    replay::replace_file_bytes(path_, replay::write_c3d_bytes(take));
    marks_.clear();
    lock_.release();
}

double Recorder::mark(const std::string& label, const std::string& description) {
    if (!writer_.is_open() || writer_.frame_count() == 0 || !(rate_hz_ > 0)) return -1;
    if (marks_.size() >= 255) return -1;  // a C3D holds 255 events
    const double t = static_cast<double>(writer_.frame_count() - 1) / rate_hz_;
    marks_.push_back({label, "General", description, t});
    return t;
}

}  // namespace mofrag::capture
