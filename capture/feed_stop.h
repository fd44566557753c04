#pragma once
// SIGINT / SIGTERM as a polled flag, so feed commands can finalise their files cleanly.

namespace mofrag::capture {

/// Installs handlers for SIGINT and SIGTERM that set a flag (and ignores SIGPIPE, SIGXFSZ).
void install_stop_signals();
/// True once SIGINT or SIGTERM arrived.
bool stop_requested();

}  // namespace mofrag::capture
