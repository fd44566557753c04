// Reference video beside takes: one recorder per take on a source opened once.
#include "hardware/reference_video.h"

#include "core/error.h"

namespace mofrag::hardware {

namespace fs = std::filesystem;

ReferenceVideo::ReferenceVideo(const std::string& spec, const Clock& clock, const VideoMode& mode,
                               VideoRecorderOptions options)
    : ReferenceVideo(open_video_source(spec, clock, mode), std::move(options)) {}

ReferenceVideo::ReferenceVideo(std::unique_ptr<VideoSource> source, VideoRecorderOptions options)
    : source_(std::move(source)), options_(std::move(options)) {
    if (!source_) throw UsageError("a reference video needs a source");
    std::string why;
    if (!options_.valid(&why)) throw UsageError(why);
}

ReferenceVideo::~ReferenceVideo() { stop(); }

const VideoSourceInfo& ReferenceVideo::info() const { return source_->info(); }

fs::path ReferenceVideo::video_path_for(const fs::path& take) {
    fs::path p = take;
    return p.replace_extension(".mp4");
}

fs::path ReferenceVideo::table_path_for(const fs::path& take) {
    fs::path p = take;
    return p.replace_extension(".video.json");
}

void ReferenceVideo::start(const fs::path& take) {
    if (recorder_) discard();
    note_.clear();
    take_ = take;
    recorder_ = std::make_unique<VideoRecorder>(*source_, video_path_for(take), options_);
    note_ = recorder_->note();
    try {
        recorder_->start();
    } catch (...) {
        discard();
        throw;
    }
}

bool ReferenceVideo::recording() const { return recorder_ != nullptr; }

void ReferenceVideo::stop() {
    if (recorder_) recorder_->stop();
}

TakeVideo ReferenceVideo::finish(const MocapTimeline& timeline) {
    TakeVideo out;
    if (!recorder_) return out;
    recorder_->stop();
    out.video = recorder_->result();
    recorder_.reset();
    std::error_code ec;
    if (!out.video.error.empty())
        out.problem = out.video.error;
    else if (out.video.frames_written == 0)
        out.problem = source_->info().source + ": no video frame was captured";
    if (timeline.frame_count <= 0 || out.video.frames_written == 0) {
        if (!out.video.file.empty()) fs::remove(out.video.file, ec);
        out.video.file.clear();
        return out;
    }
    out.table = table_path_for(take_);
    try {
        write_frame_table(out.table, out.video, timeline);
    } catch (...) {
        fs::remove(out.video.file, ec);
        fs::remove(out.table, ec);
        throw;
    }
    return out;
}

void ReferenceVideo::discard() noexcept {
    if (!recorder_) return;
    recorder_->stop();
    std::error_code ec;
    fs::remove(recorder_->file(), ec);
    recorder_.reset();
}

const std::string& ReferenceVideo::note() const { return note_; }

}  // namespace mofrag::hardware
