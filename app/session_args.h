#pragma once
// The options of a recording session, shared by `mofrag session` and `mofrag view --feed …
// --session DIR`: one set of flags, one translation into session::SessionOptions.
#include <CLI/CLI.hpp>
#include <string>
#include <vector>

#include "session/session.h"

namespace mofrag::app {

struct SessionArgs {
    std::string corpus;
    std::string prompts;
    std::string audio_device = "default";
    int audio_rate = 48000;
    std::string audio_in;
    bool vad = false;
    double vad_db = -35;
    double feed_timeout_s = 5;
    double pre_roll_s = 0.5;
    bool no_label = false;
    std::string voice = "kal_diphone";
    std::vector<std::string> lexicons;
    std::string add_to;
    std::string trigger;
    std::string video;
    std::string video_size;
};

/// Adds the session's flags to `sub`. `corpus_flag` is the flag naming the takes' folder
/// ("--corpus" for `session`, "--session" for `view`); `required` makes it and --prompts
/// required. `device_flag` names the capture device's flag (`view` has --audio-device for
/// playback, so it uses --capture-device).
void add_session_options(CLI::App* sub, SessionArgs& a, const std::string& corpus_flag, bool required,
                         const std::string& device_flag = "--audio-device");

/// The session's options for a feed at `feed` (HOST[:PORT]). Throws UsageError.
session::SessionOptions session_options(const SessionArgs& a, const std::string& feed);

/// One line saying how a session went.
std::string session_summary_line(const session::SessionSummary& s);

}  // namespace mofrag::app
