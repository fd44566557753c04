#pragma once
// What a pedal's button, a monitor's key or a session's command line asks of a recording: one
// set of commands for `record`, `view --feed` and `session`, and one rule for what they do to
// the recording switch.
#include <optional>

namespace mofrag {

/// A command to a recording. toggle / start / stop / mark drive any recording; next, retake
/// and skip move a session through its prompts (a plain recording ignores them).
enum class TakeCommand { toggle, start, stop, next, retake, skip, mark };

/// Whether a recording runs after `c` when it was `recording`: start → on, stop → off,
/// toggle → the other; std::nullopt for a command that does not switch it (mark, next,
/// retake, skip).
constexpr std::optional<bool> recording_after(TakeCommand c, bool recording) {
    switch (c) {
        case TakeCommand::start: return true;
        case TakeCommand::stop: return false;
        case TakeCommand::toggle: return !recording;
        default: return std::nullopt;
    }
}

}  // namespace mofrag
