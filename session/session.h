#pragma once
// A recording session for extending a corpus: one take per prompt from a live feed (the
// live path's feed source and engine, so a take holds exactly what a monitor shows) with
// its audio on the same monotonic clock, start / stop on a command (or by voice activity),
// retake / skip / next, resumable from a state file in the corpus folder. A take is never
// overwritten: a retake gets a new name and the old one is kept and marked.
//
// Each take NAME (p<prompt>_t<take>) writes NAME.c3d (markers, and the audio as ANALOG
// channels at a whole multiple of the frame rate), NAME.wav (the captured samples as they
// are) and NAME.take.json (prompt, frame and sample counts, the measured audio/motion
// offset, whether the feed dropped during the take). The folder's session.json holds the
// prompts' state. Each take is labelled from its prompt (NAME.TextGrid, NAME.label.json) on a
// worker thread while the next one records; an accepted take joins a corpus (`add_to`).
//
// The same session runs under a monitor: `monitor` receives the view states of the session's
// own engine (so the monitor shows exactly what a take records) with the session panel's
// state in ViewState::session, and the panel's commands come back through a PanelCommands.
#include <cstdint>
#include <filesystem>
#include <functional>
#include <istream>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "align/label.h"
#include "core/view_state.h"
#include "live/engine.h"

namespace mofrag::deform {
struct FaceBinding;
}
namespace mofrag::hardware {
class UsbTrigger;
}

namespace mofrag::session {

/// The monitor's controls for a session: the session panel's commands (and the monitor's
/// record button as start / stop), queued from the UI thread for run_session.
class PanelCommands final : public ViewController {
public:
    void session_command(const std::string& command) override { push(command); }
    void set_recording(bool on) override { push(on ? "start" : "stop"); }
    void push(std::string command);
    /// The commands queued since the last call, oldest first.
    std::vector<std::string> take();

private:
    std::mutex mutex_;
    std::vector<std::string> queue_;
};

/// A take as written.
struct TakeRecord {
    std::string name;                 ///< file stem, e.g. "p002_t1"
    int prompt = 0;                   ///< 0-based prompt index
    std::string text;                 ///< the prompt
    std::filesystem::path c3d, wav, sidecar;
    std::int64_t frames = 0;          ///< point frames in the C3D (gaps occluded)
    std::int64_t received = 0;        ///< frames received during the take
    std::int64_t audio_samples = 0;   ///< sample frames in NAME.wav
    int audio_rate = 0;               ///< of NAME.wav
    int analog_rate = 0;              ///< of the C3D's audio channel
    /// Clock time of the first audio sample minus that of the first frame, s: audio sample i
    /// belongs to motion time audio_offset_s + i / audio_rate after the first frame.
    double audio_offset_s = 0;
    /// Clock time of the first frame: the feed's frame numbers at its rate, dated by the
    /// least delayed frame received (so one late frame does not move the take).
    double motion_start_s = 0;
    /// Of the take, seconds before its start command (or voice onset): the pre-roll it got.
    double pre_roll_s = 0;
    bool feed_dropped = false;        ///< the feed disconnected or stalled during the take (and did not simply end)
    /// The feed ended during the take: the server closed the connection after its last frame
    /// (a served take that ran out) and no frame came after; the take holds every frame sent.
    bool feed_ended = false;
    /// Marks made during the take (`mark`, e.g. a pedal), s after its first frame; written as
    /// C3D events labelled "Mark" and into the sidecar.
    std::vector<double> marks_s;
    std::string audio_error;          ///< why there is no sound (the take is then markers only)
    /// The sound ran out before the take did (a rehearsal WAV shorter than the take, a device
    /// that stopped delivering): audio_samples < audio_expected. Marked in the sidecar
    /// ("audio_short") and warned about; the WAV holds what there was.
    bool audio_short = false;
    std::int64_t audio_expected = 0;  ///< sample frames the take's length asks for
    /// The session was killed while recording the take: NAME.c3d and NAME.wav hold what
    /// reached the disk (all but the last second at most), recovered on the next run.
    bool partial = false;
    std::filesystem::path video, video_table;  ///< NAME.mp4 and NAME.video.json (empty: no video)
    std::int64_t video_frames = 0;    ///< frames in the video
    std::int64_t video_dropped = 0;   ///< frames the encoder could not keep up with
    std::string video_error;          ///< why the video stopped or has no frame ("" if it did not)
};

/// Settings of a session.
struct SessionOptions {
    std::string host = "127.0.0.1";
    int port = 801;
    std::filesystem::path corpus;     ///< folder the takes and session.json go to (created)
    std::filesystem::path prompts;    ///< one prompt a line (blank lines and # comments skipped)
    std::string audio_device = "default";
    int audio_rate = 48000;           ///< capture rate asked of the device
    /// A rehearsal recording instead of a device: its sample 0 is paired with the first
    /// frame the feed delivers.
    std::optional<std::filesystem::path> audio_in;
    bool vad = false;                 ///< start / stop takes by voice activity
    double vad_threshold_db = -35;    ///< RMS level over 20 ms windows that counts as voice, dBFS
    double vad_start_s = 0.1;         ///< voice this long starts a take
    double vad_stop_s = 0.6;          ///< silence this long stops it
    double feed_timeout_s = 5;        ///< no first frame within this long: "no feed"
    double stall_s = 0.5;             ///< no frame for this long during a take: the feed dropped
    /// A take begins this long before its start (the key, the pedal, or the onset of voice
    /// that `vad` detected), with the frames received since the previous take ended (never
    /// before it, nor before the feed's first frame): the actor's lead-in silence is kept
    /// when the key comes late, and a voice start keeps the speech that set it off.
    double pre_roll_s = 0.5;
    /// Label each take from its prompt as it is written (NAME.TextGrid, NAME.label.json), on a
    /// worker thread; a take that cannot be labelled is kept and said so.
    bool label = true;
    align::LabelOptions labelling;
    /// Corpus folder (with units.mfdb) that a take accepted with `a` is added to, after its
    /// label is written (flagged or not: accepting is the operator's word); empty: none.
    std::filesystem::path add_to;
    /// A USB pedal or button box, VID:PID[:MAP.json] (hardware::parse_trigger_spec), opened
    /// before anything else; its buttons give start / stop / next / retake / skip / mark.
    std::string trigger;
    /// Reference video: a camera (/dev/videoN) or a video file played as one
    /// (hardware::open_video_source), opened before anything else; each take writes NAME.mp4
    /// and its frame-time table NAME.video.json. Empty: none.
    std::string video;
    std::string video_size;           ///< a camera's WxH@FPS (hardware::parse_video_mode); empty: its own
    /// The same pedal already opened (a monitor opens it before its window); used instead of
    /// opening `trigger`.
    std::shared_ptr<hardware::UsbTrigger> trigger_device;
    /// A monitor of the session: receives the view states of the session's engine (≤
    /// monitor_hz), the face deformed when `face` is given, ViewState::session filled in.
    std::function<void(std::shared_ptr<const ViewState>)> monitor;
    double monitor_hz = 60;
    std::shared_ptr<const deform::FaceBinding> face;
    live::EngineOptions engine;
    /// The monitor's session panel (its commands are taken like the input stream's).
    std::shared_ptr<PanelCommands> panel;
    /// False: the input stream's end does not quit (a monitor's panel or `q` does), and the
    /// session stays up after the last prompt until quit.
    bool end_of_input_quits = true;
    /// Called after each take is written, on the session's thread.
    std::function<void(const TakeRecord&)> on_take;
    /// Called on `a` (accept) for the prompt's newest take, after its label is written,
    /// instead of adding it to `add_to`; its return value is recorded as accepted / not.
    std::function<bool(const TakeRecord&)> on_accept;
    /// Polled while the session runs (never blocking): commands from elsewhere than the input
    /// stream (a pedal), taken before the next input line. Besides the keys' commands ("" =
    /// Enter, "r", "s", "n", "a", "q") they may be "start" and "stop" (only in the other
    /// state) and "mark" (a mark in the take being recorded).
    std::function<std::vector<std::string>()> external_commands;
    /// Receives the terminal UI's lines (prompt, state); default none. Called from the session's
    /// thread and the labelling worker, never at once.
    std::function<void(const std::string&)> ui;
    /// Receives warnings ("mofrag: warning: …"); default stderr. Same threads as `ui`.
    std::function<void(const std::string&)> warn;
    bool valid(std::string* why) const;
};

/// How a session went.
struct SessionSummary {
    int prompts = 0;
    int resumed_at = 0;               ///< prompt the session started at (0 unless resumed)
    bool resumed = false;
    int recorded = 0;                 ///< prompts with a kept take
    int skipped = 0;
    bool finished = false;            ///< every prompt recorded or skipped
    std::vector<TakeRecord> takes;    ///< written in this run, in order
    std::vector<std::string> retaken; ///< earlier takes marked as retaken in this run
    double feed_rate_hz = 0;
    std::string audio_source;         ///< "device NAME" or the WAV's path
    int labelled = 0;                 ///< takes labelled in this run
    int flagged = 0;                  ///< of those, flagged as not matching their prompt
    int added = 0;                    ///< takes added to the `add_to` corpus
    int audio_short = 0;              ///< takes written in this run whose sound ran out early
    /// Feed frames dropped unprocessed because the live path fell behind and the client's
    /// queue was full (capture::ClientStats::queue_overflows); a warning line says so.
    std::int64_t frames_lost = 0;
    /// Takes of a killed earlier run found on resume: cut short mid-take (kept, marked
    /// partial) or written but not yet in session.json.
    std::vector<std::string> recovered;
};

/// The prompts of a file. Throws IoError (missing / unreadable), Error (no prompt in it).
std::vector<std::string> read_prompts(const std::filesystem::path& path);

/// Runs a session, reading commands a line at a time from `commands` (a terminal or a pipe):
/// "" (Enter) start / stop, "r" retake, "s" skip, "n" next, "a" accept, "q" quit; end of
/// input quits. A take in progress is stopped and written before quitting. Throws
/// UsageError (options, prompts), IoError (a write failed: that take is removed, earlier
/// ones are kept), Error (no feed, audio device): one line each. The state is saved after
/// every change.
SessionSummary run_session(const SessionOptions& options, std::istream& commands);

/// The summary as JSON text (for --json).
std::string summary_json(const SessionSummary& summary);

}  // namespace mofrag::session
