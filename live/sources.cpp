#include "live/sources.h"

#include <algorithm>
#include <chrono>
#include <thread>

#include "capture/session_log.h"
#include "capture/vicon_frames.h"
#include "capture/vicon_wire.h"
#include "core/error.h"
#include "replay/take_io.h"

namespace mofrag::live {

namespace fs = std::filesystem;

namespace {

std::string lower_ext(const fs::path& p) {
    std::string e = p.extension().string();
    std::transform(e.begin(), e.end(), e.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    return e;
}

}  // namespace

Pacer::Pacer(const Pacing& pacing)
    : pacing_(pacing),
      clock_(pacing.clock ? pacing.clock : &own_clock_),
      stamp_(pacing.stamp_clock ? pacing.stamp_clock : clock_) {}

bool Pacer::due(double t_rel) {
    if (!pacing_.paced) return true;
    if (!started_) {
        origin_ = pacing_.origin_s ? *pacing_.origin_s : clock_->now_s();
        started_ = true;
    }
    const double wait = origin_ + t_rel - clock_->now_s();
    if (wait <= 0) return true;
    if (!pacing_.sleep) return false;
    std::this_thread::sleep_for(std::chrono::duration<double>(std::min(wait, pacing_.max_wait_s)));
    return origin_ + t_rel - clock_->now_s() <= 0;
}

TakeSource::TakeSource(Take take, Pacing pacing) : take_(std::move(take)), pacer_(pacing) {
    if (take_.frames.empty()) throw UsageError("the take has no frames");
    rate_ = take_.rate_hz > 0 ? take_.rate_hz : 60;
}

void TakeSource::seek(std::int64_t row) { row_ = std::clamp<std::int64_t>(row, 0, take_.frame_count()); }

MarkerFrame TakeSource::hand_out() {
    MarkerFrame f = take_.frames[static_cast<size_t>(row_)];
    // Frame times from frame numbers, as the feed client computes them.
    f.source_time_s = static_cast<double>(f.index) / rate_;
    f.receive_time_s = pacer_.stamp();
    ++row_;
    return f;
}

std::optional<MarkerFrame> TakeSource::next() {
    if (row_ >= take_.frame_count()) return std::nullopt;
    const double t = static_cast<double>(take_.frames[static_cast<size_t>(row_)].index) / rate_;
    const double t0 = static_cast<double>(take_.frames.front().index) / rate_;
    if (!pacer_.due(t - t0)) return std::nullopt;
    return hand_out();
}

std::optional<MarkerFrame> TakeSource::next_now() {
    if (row_ >= take_.frame_count()) return std::nullopt;
    return hand_out();
}

SessionLogSource::SessionLogSource(const fs::path& path, Pacing pacing) : pacer_(pacing) {
    const capture::SessionLog log = capture::read_session_log(path);
    info_.records = static_cast<std::int64_t>(log.records.size());
    info_.truncated = log.truncated;
    info_.feed = log.feed;
    capture::FrameAssembler assembler;
    capture::wire::ServerPacket p;
    for (const auto& r : log.records) {
        if (r.kind != capture::LogRecordKind::Packet) continue;
        if (!capture::wire::decode_server_packet(r.bytes.data(), r.bytes.size(), p).ok()) {
            ++info_.malformed;
            continue;
        }
        MarkerFrame f;
        if (!assembler.assemble(p, r.time_s, f)) continue;  // ObjectEnums, ping echoes
        frames_.push_back({r.time_s, std::move(f)});
    }
    if (frames_.empty()) throw FormatError(path, "the session log holds no frame packets");
    info_.frames = static_cast<std::int64_t>(frames_.size());
    layout_ = assembler.layout();
    rate_ = assembler.rate_hz();
}

std::optional<MarkerFrame> SessionLogSource::next() {
    if (next_ >= frames_.size()) return std::nullopt;
    const Timed& t = frames_[next_];
    if (!pacer_.due(t.time_s - frames_.front().time_s)) return std::nullopt;
    MarkerFrame f = t.frame;
    f.receive_time_s = pacer_.stamp();
    ++next_;
    return f;
}

TakeInput load_take_input(const fs::path& input) {
    TakeInput in;
    std::error_code ec;
    if (fs::is_directory(input, ec)) {
        // A synthesis output folder: one take file, optionally a WAV. Prefer names that say
        // what they are (the sorted first *.c3d over truth/ copies, which sit in a subfolder).
        std::vector<fs::path> takes, wavs;
        for (const auto& e : fs::directory_iterator(input)) {
            if (!e.is_regular_file()) continue;
            const std::string x = lower_ext(e.path());
            if (x == ".c3d" || x == ".trc") takes.push_back(e.path());
            if (x == ".wav") wavs.push_back(e.path());
        }
        std::sort(takes.begin(), takes.end());
        std::sort(wavs.begin(), wavs.end());
        if (takes.empty()) throw UsageError(input.string() + ": no .c3d or .trc take in this folder");
        in.path = takes.front();
        in.take = replay::read_take(in.path);
        fs::path same = in.path;
        same.replace_extension(".wav");
        if (fs::exists(same)) in.audio = same;
        else if (!wavs.empty()) in.audio = wavs.front();
        return in;
    }
    if (!fs::exists(input, ec)) throw IoError(input, "no such file or folder");
    const std::string x = lower_ext(input);
    if (x != ".c3d" && x != ".trc")
        throw UsageError(input.string() + ": expected a .c3d or .trc take or a synthesis output folder");
    in.path = input;
    in.take = replay::read_take(input);
    fs::path wav = input;
    wav.replace_extension(".wav");
    if (fs::exists(wav)) in.audio = wav;
    return in;
}

std::unique_ptr<capture::ViconClient> open_feed(const std::string& host, int port, const Clock* clock,
                                                capture::SessionLogWriter* session_log,
                                                std::function<void(const std::string&)> log, double feed_timeout_s) {
    capture::ClientOptions co;
    co.host = host;
    co.port = port;
    co.feed_timeout_s = feed_timeout_s;
    co.clock = clock;
    co.next_timeout_s = 0.1;
    co.session_log = session_log;
    if (log) co.log = std::move(log);
    auto client = std::make_unique<capture::ViconClient>(co);
    client->start();
    return client;
}

}  // namespace mofrag::live
