#pragma once
// The command-line program's one pool of child processes: `sweep` and `figures` run their cases
// as separate `cellspread run` processes, at most `jobs` at once, each with its stdout and stderr
// in a log of its own. The pool starts the tasks in order, waits for any child, and passes a
// SIGINT/SIGTERM the parent got (scene/interrupt.hpp) on to the running children, which write
// their checkpoints; it starts nothing after a signal. What a task is, what a finished one means
// and when to stop starting are the caller's (PoolCallbacks).

#include <sys/types.h>

#include <cstddef>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

namespace cellspread {

/// One child: its argv (arguments[0] the program) and the log its output is appended to.
struct ChildLaunch {
  std::vector<std::string> arguments;
  std::filesystem::path log;
};

struct PoolCallbacks {
  /// Task i's launch, or nothing when it needs no run (it then counts as done at once).
  std::function<std::optional<ChildLaunch>(std::size_t task)> launch;
  /// Task i ended with `exit_code` (as a shell reports it) after `seconds` of wall time. Returns
  /// true when no further task may start: the running children then get SIGTERM.
  std::function<bool(std::size_t task, int exit_code, double seconds)> finished;
  /// Task i could not be started (`why`: the program or its log). Returns true to stop as
  /// `finished` does; when empty, the error propagates to the caller.
  std::function<bool(std::size_t task, const std::string& why)> not_started;
};

/// Runs tasks 0 .. count - 1, at most `jobs` children at once, until every started child has
/// ended. Returns true when it stopped starting early (a callback asked, or a signal came).
bool run_process_pool(std::size_t count, int jobs, const PoolCallbacks& callbacks);

/// Starts arguments[0] with `arguments` as its argv, stdout and stderr appended to `log` (an empty
/// path: on this process's). Returns its pid; throws InputError naming the log when it cannot be
/// opened, std::runtime_error when the program cannot start.
/// With `interrupts_held` the child starts with SIGINT and SIGTERM blocked (the mask survives
/// exec): a `cellspread run` child unblocks them once its handlers are in place
/// (scene/interrupt.hpp), so a stop sent while it is still starting is recorded, not fatal.
pid_t spawn_logged(const std::vector<std::string>& arguments, const std::filesystem::path& log,
                   bool interrupts_held = false);

/// What a program printed (stdout and stderr together) and how it ended.
struct CapturedRun {
  int exit_code = 0;   ///< as exit_code_of reports it; 127 when the program could not start
  std::string output;
};

/// Runs arguments[0] with `arguments` as its argv (no shell), waits for it and returns its
/// output: what the SLURM commands (sbatch, squeue) answer.
CapturedRun run_capturing(const std::vector<std::string>& arguments);

/// Waits for the child `pid` (through signals) and returns its exit code as exit_code_of does.
int wait_for_exit(pid_t pid);

/// A child's exit code as a shell reports it (128 + signal for a killed child).
int exit_code_of(int wait_status);

}  // namespace cellspread
