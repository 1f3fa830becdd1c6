// SIGINT and SIGTERM as a request to stop, for the long-running processes
// (the daemon and the simulator). The handler only records the signal; it
// is installed without SA_RESTART, so that a sleep or poll returns (EINTR)
// at once and the loop sees the request on its next check.
#pragma once

namespace gpmpc::setup {

// Installs the handler for SIGINT and SIGTERM (start-up).
void install_stop_signal_handlers() noexcept;

// The signal that asked to stop (SIGINT or SIGTERM), 0 while none has;
// async-signal-safe to read, allocation-free.
int stop_signal() noexcept;

// "SIGINT", "SIGTERM", or "none".
const char* stop_signal_name() noexcept;

}  // namespace gpmpc::setup
