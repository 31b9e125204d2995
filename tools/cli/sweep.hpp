#pragma once
// Sweeps: a study that declares [[sweep]] cases runs each case as its own `cellspread run`
// process (up to `jobs` at once), each into OUT/<case>/ with its log in OUT/<case>.log.
// Every case is checked before any starts (its parameters, resources and fixed step, its
// folder and log names, OUT itself); the sweep holds OUT's lock, each case its own folder's.
// Restartable: a case whose results.h5 says "complete" is not rerun, a case with a checkpoint
// is resumed from it (`run --resume`), anything else starts afresh. A case that cannot start
// (exit 1, 2 or 5: refused, an internal error, no room to write) stops the sweep: no further
// case starts, the running ones get SIGTERM (they checkpoint), and the sweep exits with that
// case's code naming it and its log. SIGINT/SIGTERM reach the running cases (same process
// group), which write their checkpoints; the sweep waits for them and says how to go on: the
// same command again.

#include "params/study.hpp"

#include <filesystem>
#include <string>
#include <vector>

namespace cellspread {

struct SweepOptions {
  std::string executable;          ///< the cellspread program the cases run with
  std::string study_path;          ///< the study as given on the command line
  std::vector<std::string> overrides;  ///< the command line's --set, before each case's own
  std::string output_folder;       ///< empty: runs/<study name>
  int jobs = 1;                    ///< cases running at once
  bool quiet = false;
  bool force = false;              ///< past the resource checks (--force), for every case
};

/// What the sweep found or did with one case.
enum class CaseAction { skip_complete, skip_failed, resume, start };

/// The action for a case folder: complete results -> skip, a checkpoint -> resume, else start.
/// With keep_failed, results whose status is "failed: ..." are kept too (skip_failed): for
/// studies whose failures are the measurement (studies/speed/stability*.toml), where a rerun
/// would fail the same way.
CaseAction sweep_case_action(const std::string& case_folder, bool keep_failed = false);

/// How a sweep's log says what it does with a case ("complete, skipped", "starting", ...).
const char* case_action_name(CaseAction action);

/// The command line of one case: a plain run of the study with the case's overrides after the
/// command line's, or a resume of its folder (the figures command runs cases with it too).
std::vector<std::string> sweep_case_arguments(const SweepOptions& options, const SweepCase& sweep_case,
                                              const std::filesystem::path& case_folder, CaseAction action);

/// Checks every case (bad input throws InputError before anything runs), then runs them.
/// Returns 0 when every case completed, 4 when some failed, the failing case's code when one
/// could not start (1, 2 or 5), 128 + signal when interrupted.
int run_sweep(const Study& study, const SweepOptions& options);

}  // namespace cellspread
