#include "app/session_args.h"

#include "align/label.h"
#include "capture/vicon_client.h"
#include "core/error.h"

namespace mofrag::app {

void add_session_options(CLI::App* sub, SessionArgs& a, const std::string& corpus_flag, bool required,
                         const std::string& device_flag) {
    auto* corpus = sub->add_option(corpus_flag, a.corpus, "folder the takes and session.json go to");
    auto* prompts = sub->add_option("--prompts", a.prompts, "prompts file, one a line (e.g. from `mofrag corpus suggest --out`)");
    if (required) {
        corpus->required();
        prompts->required();
    }
    sub->add_option(device_flag, a.audio_device, "ALSA capture device (default: default)");
    sub->add_option("--audio-rate", a.audio_rate, "capture rate, Hz (default 48000)");
    sub->add_option("--audio-in", a.audio_in, "a rehearsal WAV paired with the feed instead of a device");
    sub->add_flag("--vad", a.vad, "start and stop takes by voice activity");
    sub->add_option("--vad-db", a.vad_db, "voice level, dBFS RMS (default -35)");
    sub->add_option("--pre-roll", a.pre_roll_s,
                    "seconds a take begins before its start key, pedal or voice onset (default 0.5; 0: none)");
    sub->add_option("--feed-timeout", a.feed_timeout_s, "seconds to wait for the first frame (default 5)");
    sub->add_flag("--no-label", a.no_label, "do not label the takes (NAME.TextGrid, NAME.label.json) as they are written");
    sub->add_option("--voice", a.voice, "Festival voice of the labelling reference (default kal_diphone)");
    sub->add_option("--lexicon", a.lexicons, "file of `word PHONES` lines for words no dictionary holds (repeatable)");
    sub->add_option("--trigger", a.trigger, "USB HID pedal or button box VID:PID[:MAP.json] (see `mofrag devices`)");
    sub->add_option("--video", a.video,
                    "reference video from a camera (/dev/videoN) or a video file played as one: NAME.mp4 and its "
                    "frame-time table NAME.video.json per take");
    sub->add_option("--video-size", a.video_size, "camera format WxH@FPS, WxH or @FPS (default: the camera's own)");
    sub->add_option("--add-to", a.add_to, "corpus folder (with units.mfdb) that an accepted take (key a) is added to");
}

session::SessionOptions session_options(const SessionArgs& a, const std::string& feed) {
    session::SessionOptions o;
    const auto [host, port] = capture::parse_feed_address(feed);
    o.host = host;
    o.port = port;
    o.corpus = a.corpus;
    o.prompts = a.prompts;
    o.audio_device = a.audio_device;
    o.audio_rate = a.audio_rate;
    if (!a.audio_in.empty()) o.audio_in = a.audio_in;
    o.vad = a.vad;
    o.vad_threshold_db = a.vad_db;
    o.feed_timeout_s = a.feed_timeout_s;
    o.pre_roll_s = a.pre_roll_s;
    o.label = !a.no_label;
    o.labelling.voice = a.voice;
    for (const auto& f : a.lexicons)
        for (const auto& [word, phones] : align::read_lexicon(f)) o.labelling.lexicon[word] = phones;
    o.add_to = a.add_to;
    o.trigger = a.trigger;
    o.video = a.video;
    o.video_size = a.video_size;
    std::string why;
    if (!o.valid(&why)) throw UsageError(why);
    return o;
}

std::string session_summary_line(const session::SessionSummary& s) {
    std::string line = "mofrag session: " + std::to_string(s.takes.size()) + " take(s) written, " +
                       std::to_string(s.recorded) + "/" + std::to_string(s.prompts) + " prompts recorded, " +
                       std::to_string(s.skipped) + " skipped";
    if (s.labelled > 0 || s.flagged > 0)
        line += ", " + std::to_string(s.labelled) + " labelled (" + std::to_string(s.flagged) + " flagged)";
    if (s.added > 0) line += ", " + std::to_string(s.added) + " added to the corpus";
    if (s.audio_short > 0) line += ", " + std::to_string(s.audio_short) + " with the sound shorter than the take";
    if (s.frames_lost > 0) line += ", " + std::to_string(s.frames_lost) + " feed frames lost to a full queue";
    if (s.finished) line += " (finished)";
    return line;
}

}  // namespace mofrag::app
