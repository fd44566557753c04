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

ReferenceVideo::~ReferenceVideo() {
    on_frame_ = nullptr;  // no preview after the recording stops
    stop();
    stop_preview();
}

void ReferenceVideo::preview(std::function<void(const VideoFrame&)> on_frame) {
    stop_preview();
    on_frame_ = std::move(on_frame);
    options_.on_frame = on_frame_;
    if (!recorder_) start_preview();
}

void ReferenceVideo::start_preview() noexcept {
    if (!on_frame_ || preview_thread_.joinable()) return;
    try {
        source_->start();
    } catch (const std::exception&) {
        return;  // the next take's start says why
    }
    preview_stop_ = false;
    preview_thread_ = std::thread([this] {
        VideoFrame frame;
        while (!preview_stop_.load()) {
            if (!source_->next(&frame, 0.05)) {
                if (source_->finished()) break;
                continue;
            }
            try {
                on_frame_(frame);
            } catch (...) {
                // A live view that fails changes nothing else.
            }
        }
    });
}

void ReferenceVideo::stop_preview() noexcept {
    if (!preview_thread_.joinable()) return;
    preview_stop_ = true;
    preview_thread_.join();
    source_->stop();
}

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
    stop_preview();  // the recorder reads the source now
    note_.clear();
    take_ = take;
    try {
        recorder_ = std::make_unique<VideoRecorder>(*source_, video_path_for(take), options_);
        note_ = recorder_->note();
        recorder_->start();
    } catch (...) {
        discard();
        start_preview();
        throw;
    }
}

bool ReferenceVideo::recording() const { return recorder_ != nullptr; }

void ReferenceVideo::stop() {
    if (!recorder_ || stopped_) return;
    recorder_->stop();
    stopped_ = recorder_->result();  // before the live view reads the source again
    start_preview();
}

TakeVideo ReferenceVideo::finish(const MocapTimeline& timeline) {
    TakeVideo out;
    if (!recorder_) return out;
    stop();
    out.video = std::move(*stopped_);
    stopped_.reset();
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
    stopped_.reset();
    start_preview();
}

const std::string& ReferenceVideo::note() const { return note_; }

}  // namespace mofrag::hardware
