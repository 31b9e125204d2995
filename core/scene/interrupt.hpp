#pragma once
// SIGINT and SIGTERM during `cellspread run`: the handler only records which signal came. The
// CLI installs it as soon as the command line is read, before any output exists; the run polls
// it before it writes its first file (stopped there, it leaves nothing) and between steps
// (stopped there, it writes a checkpoint and the results), and exits with 128 + the signal
// number (130 for SIGINT, 143 for SIGTERM), as a shell reports a process killed by that signal.

namespace cellspread {

/// Installs the handlers for the rest of the process (never restored): what the CLI does, so
/// that a signal arriving while the process exits cannot kill it with the default action.
void install_interrupt_handlers_for_process();

/// Unblocks SIGINT and SIGTERM (a parent may start a run with them blocked, cli/process_pool.hpp):
/// one that came while they were blocked is delivered now, to the handlers if installed.
void release_held_interrupts();

/// The signal that asked the process to stop since the handlers were installed, or 0 (also
/// when none are installed).
int requested_interrupt();

/// A run stopped by `signal_number` before it wrote anything into `folder`: says so on stderr
/// (one line) and returns the exit code, 128 + signal_number.
int interrupted_before_start(int signal_number, const char* folder);

/// The process exit code for a run stopped by `signal_number`: 128 + signal_number.
int interrupted_exit_code(int signal_number);

}  // namespace cellspread
