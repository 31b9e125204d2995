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
//
// On a SLURM cluster (`run STUDY --scheduler slurm`) the same cases go to sbatch as one job
// array instead, after the same checks: task i runs case i of the study's [[sweep]] list with
// `cellspread run STUDY --slurm-task --out OUT`, which decides when it starts (complete:
// nothing to do; a checkpoint: resume; else start), so a requeued or preempted task resumes.
// OUT/.slurm/ holds the batch script, SLURM's output of every task (<job>_<task>.out) and
// `jobs`, one line per submitted case (job id, case folder relative to OUT), which
// `cellspread status` reads.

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

/// Checks every case of the sweep into `folder` as its run will check it (parameters,
/// resources, fixed step, the case folder and whether another process holds it); throws
/// InputError naming the case. Cases with identical resolved parameters are checked once.
void check_sweep_cases(const Study& study, const std::filesystem::path& folder, bool force);

/// Checks every case (bad input throws InputError before anything runs), then runs them.
/// Returns 0 when every case completed, 4 when some failed, the failing case's code when one
/// could not start (1, 2 or 5), 128 + signal when interrupted.
int run_sweep(const Study& study, const SweepOptions& options);

/// `--scheduler slurm`: what sbatch is asked for besides the cases.
struct SlurmOptions {
  std::string sbatch;                         ///< the sbatch program (find_sbatch)
  std::string partition;                      ///< --partition; empty: the cluster's default
  std::string time_limit;                     ///< --time, in SLURM's formats; empty: the partition's
  std::vector<std::string> sbatch_arguments;  ///< --sbatch-arg: passed on to sbatch as given
  int threads_per_task = 1;                   ///< --cpus-per-task and OMP_NUM_THREADS of every task
  int max_running = 0;                        ///< -j N: at most N tasks of an array at once; 0: no limit
};

/// Seconds before its time limit at which a task is sent SIGTERM (sbatch --signal), so that its
/// case writes a checkpoint and requeues itself.
inline constexpr int kSlurmSignalLeadSeconds = 60;

/// The name of the folder in OUT that holds the SLURM scripts, outputs and job records.
inline constexpr const char* kSlurmFolderName = ".slurm";

/// sbatch as found on PATH; throws InputError naming `option` when it is not there.
std::string find_sbatch(const std::string& option);

/// One job array: `script` run by tasks `task_indices` (written as sbatch --array), SLURM's
/// output of each task in `slurm_folder`/<job>_<task>.out. Returns the job id. Throws InputError
/// with sbatch's answer when it refuses (an unknown partition, a bad --time).
std::string submit_job_array(const SlurmOptions& slurm, const std::filesystem::path& script,
                             const std::vector<std::size_t>& task_indices, const std::string& job_name,
                             const std::filesystem::path& slurm_folder, const std::vector<std::string>& after_ok = {});

/// Writes the batch script every task of a sweep's array runs: `cellspread run STUDY
/// --slurm-task --out OUT` with the command line's --set and --force, its exit 143 (stopped by
/// SIGTERM, checkpointed) followed by a requeue of the task when its time limit is near. With
/// `failed_run_is_result`, exit 4 (the run failed, its results written) counts as success
/// (the speed charts' stability studies).
void write_task_script(const std::filesystem::path& script, const SweepOptions& options, const std::string& out_folder,
                       bool failed_run_is_result);

/// Appends one line per case to OUT/.slurm/jobs: "<job id>_<task>\t<case folder relative to OUT>".
void record_submitted_cases(const std::filesystem::path& out, const std::string& job_id,
                            const std::vector<std::pair<std::size_t, std::filesystem::path>>& task_folders);

/// Refuses (InputError) to run or submit cases of OUT (their folders relative to OUT) whose
/// earlier SLURM submission (OUT/.slurm/jobs) squeue still lists: both would run the same case.
void refuse_cases_still_on_slurm(const std::filesystem::path& out, const std::vector<std::string>& case_folders);

/// Single-quotes `text` for a POSIX shell.
std::string shell_quoted(const std::string& text);

/// `run STUDY --scheduler slurm`: checks every case as run_sweep does, then submits those not
/// complete as one job array (nothing when all are). Prints the job id and how to follow it.
/// Returns 0 when submitted (or nothing was left to run).
int submit_sweep_to_slurm(const Study& study, const SweepOptions& options, const SlurmOptions& slurm);

/// `cellspread status DIR`: one line per run folder at or below DIR (complete, running with
/// t / t_end and steps per second, checkpointed, failed with the reason its provenance gives,
/// stopped, not started) and, for cases submitted to SLURM (DIR/.slurm/jobs), their job and
/// its state when squeue knows it. Returns 0; throws InputError when DIR is not a folder.
int print_status(const std::filesystem::path& folder);

}  // namespace cellspread
