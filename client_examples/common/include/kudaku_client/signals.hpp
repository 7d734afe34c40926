// Ctrl-C and SIGTERM as a stop request that a client's loops poll.
#pragma once

namespace kudaku::client {

/// Installs SIGINT and SIGTERM handlers that set the stop flag (and SIGPIPE is ignored, so a
/// closed output pipe is an error return, not a death). Idempotent.
void install_stop_handlers();

/// Whether a stop signal arrived (or request_stop() was called).
bool stop_requested() noexcept;

/// Sets the stop flag from code (tests, the end of a run).
void request_stop() noexcept;

/// Clears the flag (tests that run several clients in one process).
void reset_stop() noexcept;

/// The number of the last stop signal received, 0 if none.
int stop_signal() noexcept;

}  // namespace kudaku::client
