#include "cli/sweep.hpp"

#include "cli/process_pool.hpp"

#include "io/checkpoint.hpp"
#include "io/folder_lock.hpp"
#include "io/hdf5.hpp"
#include "io/run_output.hpp"
#include "scene/derived_physics.hpp"
#include "params/schema.hpp"
#include "scene/dynamics.hpp"
#include "scene/interrupt.hpp"
#include "scene/run.hpp"
#include "util/errors.hpp"

#include <sched.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <cstdlib>
#include <map>
#include <optional>
#include <set>
#include <sstream>
#include <tuple>

namespace cellspread {

namespace fs = std::filesystem;

const char* case_action_name(CaseAction action) {
  switch (action) {
    case CaseAction::skip_complete: return "complete, skipped";
    case CaseAction::skip_failed: return "failed before, kept (skipped)";
    case CaseAction::resume: return "resuming from its checkpoint";
    case CaseAction::start: return "starting";
  }
  return "";
}

/// The command line of one case: a plain run of the study with the case's overrides after the
/// command line's, or a resume of its folder.
std::vector<std::string> sweep_case_arguments(const SweepOptions& options, const SweepCase& sweep_case,
                                        const fs::path& case_folder, CaseAction action) {
  std::vector<std::string> arguments = {options.executable, "run"};
  if (action == CaseAction::resume) {
    arguments.insert(arguments.end(), {"--resume", case_folder.string()});
  } else {
    arguments.push_back(options.study_path);
    arguments.insert(arguments.end(), {"--case", sweep_case.name, "--out", case_folder.string()});
  }
  // Resuming checks the stored study against the given one, so it gets the same overrides.
  if (action == CaseAction::resume) {
    arguments.insert(arguments.end(), {options.study_path, "--case", sweep_case.name});
  }
  for (const std::string& assignment : options.overrides) arguments.insert(arguments.end(), {"--set", assignment});
  if (options.force) arguments.push_back("--force");
  arguments.push_back("--quiet");
  return arguments;
}

CaseAction sweep_case_action(const std::string& case_folder, bool keep_failed) {
  const fs::path folder(case_folder);
  const std::string status = results_status(folder / "results.h5");
  if (status == "complete") return CaseAction::skip_complete;
  if (keep_failed && status.rfind("failed", 0) == 0 && status.rfind(io::kOutputFailureStatus, 0) != 0) {
    return CaseAction::skip_failed;
  }
  std::error_code error;
  if (fs::is_regular_file(folder / io::kCheckpointFileName, error)) return CaseAction::resume;
  return CaseAction::start;
}

namespace {

/// The last non-empty line of a case's log: what it said when it stopped.
std::string last_log_line(const fs::path& log) {
  std::ifstream in(log);
  std::string line, last;
  while (std::getline(in, line)) {
    if (!line.empty()) last = line;
  }
  return last;
}

/// The resolved parameters as text that differs whenever one value does (reals in hex).
std::string exact_key(const Parameters& parameters) {
  std::string key;
  for (const ParameterInfo& info : parameter_schema()) {
    const ParameterValue value = info.get(parameters);
    if (const double* real = std::get_if<double>(&value)) {
      char text[40];
      std::snprintf(text, sizeof text, "%a", *real);
      key += text;
    } else {
      key += format_value(value);
    }
    key += '\n';
  }
  return key;
}

/// Whether a case's exit code means it could not run at all (its inputs, its folder, the
/// program), rather than a run that failed (4) or was stopped (128 + signal).
bool cannot_start(int code) { return code == 1 || code == 2 || code == 5 || code == 127; }

}  // namespace

void check_sweep_cases(const Study& study, const fs::path& folder, bool force) {
  // Every case is checked as its run will check it before any runs: a mistake in the last case
  // costs nothing.
  std::set<std::string> checked;
  for (const SweepCase& sweep_case : study.sweep) {
    try {
      const Study case_study = with_overrides(study, sweep_case.overrides);
      const fs::path case_folder = folder / sweep_case.name;
      check_output_folder(case_folder);
      // Cases with the same resolved parameters (the same study, a sweep of seeds or names) are
      // checked once: deriving the physics builds the meshes.
      const std::string parameters = exact_key(case_study.parameters);
      if (sweep_case_action(case_folder.string()) == CaseAction::start && checked.insert(parameters).second) {
        check_mesh_memory(case_study, force);
        const DerivedPhysics derived = derive_physics(case_study);
        check_run_resources(case_study, derived, case_folder, force);
        check_time_step(case_study);
      }
      if (const pid_t holder = io::folder_lock_holder(case_folder)) {
        throw InputError(case_folder.string() + ": in use by another cellspread process (pid " +
                         (holder > 0 ? std::to_string(holder) : std::string("unknown")) + ")");
      }
    } catch (const InputError& error) {
      throw InputError(std::string(error.what()) + " (sweep case '" + sweep_case.name + "' at " + sweep_case.where + ")");
    }
  }
}

namespace {

/// Gives each of `jobs` cases running at once its share of this process's cores, at least one, as
/// OMP_NUM_THREADS of the processes it starts, unless the caller set it. Cases running side by side
/// with a team each of all the cores oversubscribe them, and OpenMP teams on a shared core spin at
/// every barrier: crawl2d.toml's three cases at -j 2 on two cores take 46 s with two threads each
/// and 16 s with one. One case at a time keeps OpenMP's default (every core).
void share_cores_between_cases(int jobs) {
  if (jobs <= 1 || std::getenv("OMP_NUM_THREADS") != nullptr) return;
  cpu_set_t allowed;
  CPU_ZERO(&allowed);
  const int cores = sched_getaffinity(0, sizeof(allowed), &allowed) == 0 ? CPU_COUNT(&allowed) : 1;
  setenv("OMP_NUM_THREADS", std::to_string(std::max(1, cores / jobs)).c_str(), 1);
}

}  // namespace

int run_sweep(const Study& study, const SweepOptions& options) {
  if (study.sweep.empty()) throw InputError(study.source + ": no [[sweep]] cases to run");
  if (options.jobs < 1) throw InputError("-j " + std::to_string(options.jobs) + ": expected at least 1");
  const fs::path folder = options.output_folder.empty() ? fs::path(default_output_folder(study)) : fs::path(options.output_folder);
  check_output_folder(folder);
  check_sweep_cases(study, folder, options.force);
  std::vector<std::string> case_folders;
  for (const SweepCase& sweep_case : study.sweep) case_folders.push_back(sweep_case.name);
  refuse_cases_still_on_slurm(folder, case_folders);
  std::error_code error;
  fs::create_directories(folder, error);
  if (error) throw InputError(folder.string() + ": cannot create output folder (" + error.message() + ")");
  const io::FolderLock lock(folder);

  std::vector<int> exit_codes(study.sweep.size(), -1);
  std::optional<std::size_t> stopped_by;  // the case that could not start
  std::string start_problem;              // why it could not be started, when the sweep could not start it
  const auto start_time = std::chrono::steady_clock::now();
  const auto say = [&](const char* format, auto... values) {
    if (!options.quiet) {
      std::printf(format, values...);
      std::fflush(stdout);
    }
  };
  say("cellspread: sweep of %zu cases into %s, %d at a time (logs: %s/<case>.log)\n", study.sweep.size(),
      folder.string().c_str(), options.jobs, folder.string().c_str());

  PoolCallbacks callbacks;
  callbacks.launch = [&](std::size_t index) -> std::optional<ChildLaunch> {
    const SweepCase& sweep_case = study.sweep[index];
    const fs::path case_folder = folder / sweep_case.name;
    const CaseAction action = sweep_case_action(case_folder.string());
    say("  [%zu/%zu] %s: %s\n", index + 1, study.sweep.size(), sweep_case.name.c_str(), case_action_name(action));
    if (action == CaseAction::skip_complete) {
      exit_codes[index] = 0;
      return std::nullopt;
    }
    return ChildLaunch{sweep_case_arguments(options, sweep_case, case_folder, action),
                       folder / (sweep_case.name + ".log")};
  };
  callbacks.not_started = [&](std::size_t index, const std::string& why) {
    exit_codes[index] = 2;
    stopped_by = index;
    start_problem = why;
    return true;
  };
  callbacks.finished = [&](std::size_t index, int code, double seconds) {
    exit_codes[index] = code;
    say("  %s: exit %d after %.1f s%s\n", study.sweep[index].name.c_str(), code, seconds,
        code == 0 ? "" : " (see its log)");
    if (cannot_start(code) && !stopped_by) {
      stopped_by = index;
      return true;
    }
    return false;
  };
  share_cores_between_cases(std::min<int>(options.jobs, static_cast<int>(study.sweep.size())));
  run_process_pool(study.sweep.size(), options.jobs, callbacks);

  const double total = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_time).count();
  if (stopped_by) {
    const SweepCase& sweep_case = study.sweep[*stopped_by];
    const fs::path log = folder / (sweep_case.name + ".log");
    const std::string said = start_problem.empty() ? last_log_line(log) : start_problem;
    std::fprintf(stderr,
                 "cellspread: error: sweep stopped after %.1f s: case '%s' could not run (exit %d; %s%s%s); the other "
                 "running cases were stopped with their checkpoints, the same command goes on\n",
                 total, sweep_case.name.c_str(), exit_codes[*stopped_by], log.string().c_str(),
                 said.empty() ? "" : ": ", one_line(said).c_str());
    return exit_codes[*stopped_by];
  }
  int failed = 0, unfinished = 0;
  std::string failed_names;
  for (std::size_t i = 0; i < exit_codes.size(); ++i) {
    const int code = exit_codes[i];
    if (code < 0 || code >= 128) {
      ++unfinished;
    } else if (code != 0) {
      ++failed;
      failed_names += (failed_names.empty() ? "" : ", ") + study.sweep[i].name;
    }
  }
  if (requested_interrupt() || unfinished > 0) {
    std::printf("cellspread: sweep interrupted after %.1f s (%d cases unfinished); the same command resumes it\n", total,
                unfinished);
    return interrupted_exit_code(requested_interrupt() ? requested_interrupt() : SIGINT);
  }
  say("cellspread: sweep done in %.1f s: %zu cases, %d failed\n", total, study.sweep.size(), failed);
  if (failed > 0) {
    // On stderr even with --quiet: which runs failed, and where each says why.
    std::fprintf(stderr, "cellspread: sweep: %d of %zu cases failed (exit 4): %s; see %s/<case>.log\n", failed,
                 study.sweep.size(), failed_names.c_str(), folder.string().c_str());
  }
  return failed > 0 ? 4 : 0;
}

// ---------------------------------------------------------------------------------------------
// SLURM: the cases as one job array, each task deciding when it starts (run --slurm-task).

std::string shell_quoted(const std::string& text) {
  std::string quoted = "'";
  for (const char c : text) {
    if (c == '\'') {
      quoted += "'\\''";
    } else {
      quoted += c;
    }
  }
  return quoted + "'";
}

namespace {

/// The path of an executable `program` on PATH, "" when there is none.
std::string find_on_path(const std::string& program) {
  std::error_code error;
  const char* path_variable = std::getenv("PATH");
  const std::string folders = path_variable ? path_variable : "";
  for (std::size_t begin = 0; begin <= folders.size();) {
    std::size_t end = folders.find(':', begin);
    if (end == std::string::npos) end = folders.size();
    const std::string folder = folders.substr(begin, end - begin);
    const fs::path candidate = fs::path(folder.empty() ? "." : folder) / program;
    if (fs::is_regular_file(candidate, error) && ::access(candidate.c_str(), X_OK) == 0) return candidate.string();
    begin = end + 1;
  }
  return "";
}

/// Task indices as sbatch --array writes them: "0-2,5,7-8".
std::string array_ranges(const std::vector<std::size_t>& indices) {
  std::string ranges;
  for (std::size_t i = 0; i < indices.size();) {
    std::size_t j = i;
    while (j + 1 < indices.size() && indices[j + 1] == indices[j] + 1) ++j;
    if (!ranges.empty()) ranges += ',';
    ranges += std::to_string(indices[i]);
    if (j > i) {
      ranges += '-';
      ranges += std::to_string(indices[j]);
    }
    i = j + 1;
  }
  return ranges;
}

/// A path a job on another node (and another working folder) finds: absolute when it names an
/// existing file or folder, as given otherwise (an embedded study's name).
std::string absolute_if_exists(const std::string& path) {
  std::error_code error;
  if (path.empty() || !fs::exists(path, error)) return path;
  const fs::path absolute = fs::absolute(path, error);
  return error ? path : absolute.lexically_normal().string();
}

/// Writes `text` as an executable file, whole (a temporary renamed into place).
void write_script_file(const fs::path& script, const std::string& text) {
  const fs::path temporary = script.string() + ".tmp." + std::to_string(::getpid());
  {
    std::ofstream out(temporary, std::ios::binary | std::ios::trunc);
    out << text;
    out.close();
    if (!out) throw InputError(script.string() + ": cannot write the batch script");
  }
  std::error_code error;
  fs::permissions(temporary, fs::perms::owner_all | fs::perms::group_read | fs::perms::group_exec |
                                 fs::perms::others_read | fs::perms::others_exec, error);
  fs::rename(temporary, script, error);
  if (error) throw InputError(script.string() + ": cannot write the batch script (" + error.message() + ")");
}

/// The cases OUT/.slurm/jobs records, the latest submission of each folder only.
std::map<std::string, std::string> submitted_cases(const fs::path& out) {
  std::map<std::string, std::string> job_of_folder;
  std::ifstream in(out / kSlurmFolderName / "jobs");
  std::string line;
  while (std::getline(in, line)) {
    const std::size_t tab = line.find('\t');
    if (tab == std::string::npos || tab == 0 || tab + 1 >= line.size()) continue;
    job_of_folder[line.substr(tab + 1)] = line.substr(0, tab);
  }
  return job_of_folder;
}

/// Whether a SLURM job state is one of a job that has not ended (it may still run the case).
bool still_active(const std::string& state) {
  static constexpr const char* kEnded[] = {"BOOT_FAIL", "CANCELLED", "COMPLETED", "DEADLINE", "FAILED",
                                           "NODE_FAIL", "OUT_OF_MEMORY", "PREEMPTED", "REVOKED", "TIMEOUT"};
  for (const char* ended : kEnded) {
    if (state == ended) return false;
  }
  return true;
}

/// The state squeue gives each job array task it knows ("12_3" -> "PENDING"); empty when squeue
/// is not on PATH or does not answer (`problem` then says why, when it was there).
std::map<std::string, std::string> queued_job_states(std::string& problem) {
  std::map<std::string, std::string> states;
  const std::string squeue = find_on_path("squeue");
  if (squeue.empty()) return states;
  // This user's jobs in every state, ended ones too (while the controller remembers them, MinJobAge).
  const CapturedRun run = run_capturing({squeue, "--me", "--noheader", "--array", "--states=all", "--format=%i %T"});
  if (run.exit_code != 0) {
    problem = one_line(run.output.substr(0, run.output.find('\n')));
    return states;
  }
  std::istringstream lines(run.output);
  std::string job, state;
  while (lines >> job >> state) states[job] = state;
  return states;
}

}  // namespace

void refuse_cases_still_on_slurm(const fs::path& out, const std::vector<std::string>& case_folders) {
  const std::map<std::string, std::string> submitted = submitted_cases(out);
  if (submitted.empty()) return;
  std::string problem;
  const std::map<std::string, std::string> states = queued_job_states(problem);
  std::string busy;
  for (const std::string& case_folder : case_folders) {
    const auto found = submitted.find(case_folder);
    if (found == submitted.end()) continue;
    const auto state = states.find(found->second);
    if (state == states.end() || !still_active(state->second)) continue;
    busy += (busy.empty() ? "" : ", ") + case_folder + " (SLURM job " + found->second + " " + state->second + ")";
  }
  if (!busy.empty()) {
    throw InputError(out.string() + ": cases still submitted to SLURM: " + busy +
                     "; wait for them or cancel them (scancel JOB) first");
  }
}

std::string find_sbatch(const std::string& option) {
  const std::string sbatch = find_on_path("sbatch");
  if (sbatch.empty()) {
    throw InputError(option + ": sbatch not found on PATH (SLURM's client, Debian package slurm-client; without a " +
                     "cluster, -j N runs the cases here)");
  }
  return sbatch;
}

std::string submit_job_array(const SlurmOptions& slurm, const fs::path& script,
                             const std::vector<std::size_t>& task_indices, const std::string& job_name,
                             const fs::path& slurm_folder, const std::vector<std::string>& after_ok) {
  std::string array = array_ranges(task_indices);
  if (slurm.max_running > 0) array += "%" + std::to_string(slurm.max_running);
  std::vector<std::string> arguments = {slurm.sbatch,
                                        "--parsable",
                                        "--job-name=" + job_name,
                                        "--array=" + array,
                                        "--ntasks=1",
                                        "--cpus-per-task=" + std::to_string(slurm.threads_per_task),
                                        "--output=" + (slurm_folder / "%A_%a.out").string(),
                                        "--open-mode=append",
                                        // Preemption and requeues run the task again: it resumes.
                                        "--requeue",
                                        // B: to the batch shell, which passes it on to the case.
                                        "--signal=B:TERM@" + std::to_string(kSlurmSignalLeadSeconds)};
  if (!slurm.partition.empty()) arguments.push_back("--partition=" + slurm.partition);
  if (!slurm.time_limit.empty()) arguments.push_back("--time=" + slurm.time_limit);
  if (!after_ok.empty()) {
    std::string dependency = "--dependency=afterok";
    for (const std::string& job : after_ok) dependency += ":" + job;
    arguments.push_back(dependency);
    // A run that fails cancels what depends on it instead of leaving it pending for ever.
    arguments.push_back("--kill-on-invalid-dep=yes");
  }
  // The user's own sbatch options last: where they repeat one of ours, theirs wins.
  arguments.insert(arguments.end(), slurm.sbatch_arguments.begin(), slurm.sbatch_arguments.end());
  arguments.push_back(script.string());
  const CapturedRun run = run_capturing(arguments);
  // --parsable answers "JOBID" or "JOBID;CLUSTER" on its last line.
  std::string last_line;
  std::istringstream lines(run.output);
  for (std::string line; std::getline(lines, line);) {
    if (!line.empty()) last_line = line;
  }
  const std::string job = last_line.substr(0, last_line.find(';'));
  if (run.exit_code != 0 || job.empty() || job.find_first_not_of("0123456789") != std::string::npos) {
    throw InputError("sbatch refused the job array " + job_name + " (exit " + std::to_string(run.exit_code) +
                     "): " + one_line(run.output));
  }
  return job;
}

void write_task_script(const fs::path& script, const SweepOptions& options, const std::string& out_folder,
                       bool failed_run_is_result) {
  std::string command = shell_quoted(options.executable) + " run " + shell_quoted(absolute_if_exists(options.study_path)) +
                        " --slurm-task --out " + shell_quoted(out_folder);
  for (const std::string& assignment : options.overrides) command += " --set " + shell_quoted(assignment);
  if (options.force) command += " --force";
  command += " --quiet";
  std::string text = R"(#!/bin/bash
# Written by cellspread (run or figures --scheduler slurm): what every task of the job array runs.
# Task i runs case i of the study's [[sweep]] list (a study without cases: the study) into its
# folder under the output folder, its log beside it: nothing to do when complete, resumed from
# its checkpoint, else started. SIGTERM (a requeue, a preemption, or the signal sbatch --signal
# sends before the time limit) makes the case write a checkpoint and exit 143; when the time
# limit is what comes, the task requeues itself, and the next run resumes the case.
export OMP_NUM_THREADS="${SLURM_CPUS_PER_TASK:-1}"
)";
  text += command + " &\n";
  text += R"(case_pid=$!
trap 'kill -TERM "$case_pid" 2>/dev/null' TERM
wait "$case_pid"
code=$?
# A trapped signal ends `wait` early: wait again for the case's own exit.
while kill -0 "$case_pid" 2>/dev/null; do
  wait "$case_pid"
  code=$?
done
if [ "$code" -eq 143 ] && [ -n "${SLURM_JOB_ID:-}" ]; then
  end=$(squeue --noheader --job "$SLURM_JOB_ID" --format=%e 2>/dev/null)
  end_seconds=$(date -d "$end" +%s 2>/dev/null) || end_seconds=
  if [ -n "$end_seconds" ] && [ $((end_seconds - $(date +%s))) -le )" +
          std::to_string(2 * kSlurmSignalLeadSeconds) + R"( ]; then
    echo "cellspread task: checkpointed before the time limit; requeueing job $SLURM_JOB_ID to resume"
    scontrol requeue "$SLURM_JOB_ID"
  fi
fi
)";
  if (failed_run_is_result) {
    text += "# A failed run of this study is a measurement (its results written): a success for SLURM.\n";
    text += "if [ \"$code\" -eq 4 ]; then code=0; fi\n";
  }
  text += "exit \"$code\"\n";
  write_script_file(script, text);
}

void record_submitted_cases(const fs::path& out, const std::string& job_id,
                            const std::vector<std::pair<std::size_t, fs::path>>& task_folders) {
  std::ofstream record(out / kSlurmFolderName / "jobs", std::ios::app);
  for (const auto& [task, folder] : task_folders) {
    record << job_id << '_' << task << '\t' << folder.lexically_relative(out).generic_string() << '\n';
  }
}

int submit_sweep_to_slurm(const Study& study, const SweepOptions& options, const SlurmOptions& slurm) {
  if (study.sweep.empty()) {
    throw InputError(study.source + ": --scheduler slurm submits a study's [[sweep]] cases and this study declares " +
                     "none; run it without --scheduler");
  }
  const fs::path folder = fs::absolute(options.output_folder.empty() ? fs::path(default_output_folder(study))
                                                                     : fs::path(options.output_folder))
                              .lexically_normal();
  check_output_folder(folder);
  check_sweep_cases(study, folder, options.force);
  std::vector<std::string> case_folders;
  for (const SweepCase& sweep_case : study.sweep) case_folders.push_back(sweep_case.name);
  refuse_cases_still_on_slurm(folder, case_folders);
  const fs::path slurm_folder = folder / kSlurmFolderName;
  std::error_code error;
  fs::create_directories(slurm_folder, error);
  if (error) throw InputError(folder.string() + ": cannot create output folder (" + error.message() + ")");
  // Held while submitting: a local sweep of the same folder cannot start in between.
  const io::FolderLock lock(folder);
  std::vector<std::size_t> tasks;
  std::vector<std::pair<std::size_t, fs::path>> task_folders;
  for (std::size_t index = 0; index < study.sweep.size(); ++index) {
    const fs::path case_folder = folder / study.sweep[index].name;
    const CaseAction action = sweep_case_action(case_folder.string());
    if (!options.quiet) {
      std::printf("  [%zu/%zu] %s: %s\n", index + 1, study.sweep.size(), study.sweep[index].name.c_str(),
                  action == CaseAction::start ? "to start" : action == CaseAction::resume ? "to resume from its checkpoint"
                                                                                          : case_action_name(action));
    }
    if (action == CaseAction::skip_complete) continue;
    tasks.push_back(index);
    task_folders.emplace_back(index, case_folder);
  }
  if (tasks.empty()) {
    std::printf("cellspread: all %zu cases in %s are complete; nothing submitted\n", study.sweep.size(),
                folder.string().c_str());
    return 0;
  }
  SweepOptions task_options = options;
  task_options.study_path = absolute_if_exists(options.study_path);
  const fs::path script = slurm_folder / "sweep.sbatch";
  write_task_script(script, task_options, folder.string(), false);
  const std::string job = submit_job_array(slurm, script, tasks, "cellspread-" + fs::path(study.source).stem().string(),
                                           slurm_folder);
  record_submitted_cases(folder, job, task_folders);
  std::printf("cellspread: submitted %zu of %zu cases as SLURM job array %s (tasks %s, %d thread%s each)\n"
              "  follow: cellspread status %s   (or squeue -j %s)\n"
              "  logs: %s/<case>.log; SLURM's output: %s/%s_<task>.out\n",
              tasks.size(), study.sweep.size(), job.c_str(), array_ranges(tasks).c_str(), slurm.threads_per_task,
              slurm.threads_per_task == 1 ? "" : "s", shell_quoted(folder.string()).c_str(), job.c_str(),
              folder.string().c_str(), slurm_folder.string().c_str(), job.c_str());
  return 0;
}

// ---------------------------------------------------------------------------------------------
// Status: what each run folder holds, told apart by its lock (a live owner), results.h5's
// /provenance/status and checkpoint.h5.

namespace {

/// What status reads of one run folder.
struct RunFolderReport {
  std::string state;   ///< complete, running, checkpointed, failed, stopped, not started, queued
  std::string detail;
};

struct ResultsSummary {
  bool readable = false;
  std::string status;
  double t_end = 0.0;
  double time = 0.0;       ///< the last row of /series/time
  double steps = 0.0;      ///< the last row of /series/step, or provenance steps when complete
  double wall_seconds = 0.0;  ///< provenance wall_seconds (written when a run ends)
};

ResultsSummary read_results_summary(const fs::path& results) {
  ResultsSummary summary;
  std::error_code error;
  if (!fs::is_regular_file(results, error)) return summary;
  try {
    const io::H5File file = io::H5File::open_read_only(results);
    summary.readable = true;
    if (file.has_attribute("/provenance", "status")) {
      summary.status = file.read_attribute<std::string>("/provenance", "status");
    }
    if (file.has_attribute("/parameters/time", "t_end")) {
      summary.t_end = file.read_attribute<double>("/parameters/time", "t_end");
    }
    if (file.exists("/series/time")) {
      const std::vector<double> times = file.read_dataset<double>("/series/time").data;
      if (!times.empty()) summary.time = times.back();
    }
    if (file.exists("/series/step")) {
      const std::vector<double> steps = file.read_dataset<double>("/series/step").data;
      if (!steps.empty()) summary.steps = steps.back();
    }
    if (file.has_attribute("/provenance", "steps")) {
      summary.steps = static_cast<double>(file.read_attribute<std::int64_t>("/provenance", "steps"));
    }
    if (file.has_attribute("/provenance", "wall_seconds")) {
      summary.wall_seconds = file.read_attribute<double>("/provenance", "wall_seconds");
    }
  } catch (const std::runtime_error&) {
    summary.readable = false;
  }
  return summary;
}

struct CheckpointSummary {
  bool readable = false;
  double time = 0.0;
  double t_end = 0.0;
  double step = 0.0;
  double wall_seconds = 0.0;  ///< the run's wall time up to the checkpoint, all segments
};

CheckpointSummary read_checkpoint_summary(const fs::path& checkpoint) {
  CheckpointSummary summary;
  std::error_code error;
  if (!fs::is_regular_file(checkpoint, error)) return summary;
  try {
    const io::H5File file = io::H5File::open_read_only(checkpoint);
    summary.time = file.read_attribute<double>("/checkpoint", "time");
    summary.step = static_cast<double>(file.read_attribute<std::int64_t>("/checkpoint", "step"));
    if (file.has_attribute("/checkpoint", "wall_seconds")) {
      summary.wall_seconds = file.read_attribute<double>("/checkpoint", "wall_seconds");
    }
    if (file.has_attribute("/parameters/time", "t_end")) {
      summary.t_end = file.read_attribute<double>("/parameters/time", "t_end");
    }
    summary.readable = true;
  } catch (const std::runtime_error&) {
    summary.readable = false;
  }
  return summary;
}

/// Seconds since the epoch of a file's last change, or nothing.
std::optional<double> modified_seconds(const fs::path& file) {
  struct stat info {};
  if (::stat(file.c_str(), &info) != 0) return std::nullopt;
  return static_cast<double>(info.st_mtim.tv_sec) + 1e-9 * static_cast<double>(info.st_mtim.tv_nsec);
}

std::string formatted(const char* format, auto... values) {
  char text[256];
  std::snprintf(text, sizeof text, format, values...);
  return text;
}

/// "t = 4e-06 / 1e-05 s (40 %)".
std::string progress_text(double time, double t_end) {
  if (!(t_end > 0.0)) return formatted("t = %.4g s", time);
  return formatted("t = %.4g / %.4g s (%.0f %%)", time, t_end, 100.0 * time / t_end);
}

RunFolderReport describe_run_folder(const fs::path& folder) {
  const pid_t holder = io::folder_lock_holder(folder);
  const ResultsSummary results = read_results_summary(folder / "results.h5");
  const CheckpointSummary checkpoint = read_checkpoint_summary(folder / io::kCheckpointFileName);
  const double t_end = results.t_end > 0.0 ? results.t_end : checkpoint.t_end;
  if (holder != 0) {
    // The published results lag the run by up to a minute (io/run_output.hpp); the checkpoint
    // may be later. Steps per second: the checkpoint's steps over its wall time (the run's
    // average), else the steps the published file shows over the time since the owner locked
    // the folder.
    double time = results.time, steps = results.steps;
    fs::path source = folder / "results.h5";
    if (checkpoint.readable && checkpoint.time > time) {
      time = checkpoint.time;
      steps = checkpoint.step;
      source = folder / io::kCheckpointFileName;
    }
    std::string detail = progress_text(time, t_end);
    std::optional<double> rate;
    if (checkpoint.readable && checkpoint.wall_seconds > 0.0) {
      rate = checkpoint.step / checkpoint.wall_seconds;
    } else {
      const auto published = modified_seconds(folder / "results.h5");
      const auto locked = modified_seconds(folder / io::kFolderLockName);
      if (published && locked && *published > *locked && results.steps > 0.0) rate = results.steps / (*published - *locked);
    }
    detail += rate ? formatted(", %.0f steps/s", *rate) : std::string(", steps/s not known yet");
    detail += formatted(", step %.0f", steps);
    const auto written = modified_seconds(source);
    const auto now = std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
    if (written) detail += formatted(" (%s of %.0f s ago)", source.filename().c_str(), std::max(0.0, now - *written));
    detail += holder > 0 ? formatted(", pid %d", static_cast<int>(holder)) : std::string();
    return {"running", detail};
  }
  if (results.status == "complete") {
    std::string detail = progress_text(results.time, t_end) + formatted(", %.0f steps", results.steps);
    if (results.wall_seconds > 0.0) {
      detail += formatted(" in %.1f s wall (%.0f steps/s)", results.wall_seconds, results.steps / results.wall_seconds);
    }
    return {"complete", detail};
  }
  const bool output_failure = results.status.rfind(io::kOutputFailureStatus, 0) == 0;
  if (results.status.rfind("failed", 0) == 0 && !(output_failure && checkpoint.readable)) {
    std::string reason = results.status.substr(std::min<std::size_t>(results.status.size(), 8));  // after "failed: "
    return {"failed", one_line(reason) + " (" + progress_text(results.time, t_end) + ")"};
  }
  if (checkpoint.readable) {
    std::string detail = progress_text(checkpoint.time, t_end) + formatted(", step %.0f", checkpoint.step);
    if (checkpoint.wall_seconds > 0.0) detail += formatted(", %.0f steps/s", checkpoint.step / checkpoint.wall_seconds);
    if (output_failure) detail += "; writing failed: " + one_line(results.status);
    detail += "; resume: cellspread run --resume " + shell_quoted(folder.string());
    return {"checkpointed", detail};
  }
  std::error_code error;
  if (fs::exists(folder / io::kCheckpointFileName, error)) {
    return {"failed", "checkpoint.h5 is not readable (damaged?)"};
  }
  if (results.readable) {
    // "running" or "interrupted" with no owner and no checkpoint: killed before it could write one.
    return {"stopped", "results say \"" + one_line(results.status) + "\" at " + progress_text(results.time, t_end) +
                           " but no process runs it and there is no checkpoint; a rerun starts afresh"};
  }
  if (fs::exists(folder / "results.h5", error)) return {"failed", "results.h5 is not readable (damaged?)"};
  return {"not started", ""};
}

bool holds_run_files(const fs::path& folder) {
  std::error_code error;
  for (const char* name : {"results.h5", io::kCheckpointFileName, io::kFolderLockName}) {
    if (fs::exists(folder / name, error)) return true;
  }
  return false;
}

}  // namespace

int print_status(const fs::path& folder) {
  std::error_code error;
  if (!fs::is_directory(folder, error)) throw InputError(folder.string() + ": no such folder");
  // Results of older cellspread versions may still be open for writing by their run; HDF5's
  // file locks would refuse to read them.
  setenv("HDF5_USE_FILE_LOCKING", "FALSE", 0);
  // The run folders: DIR itself, or every folder below it (sweep cases, the figures' data/...)
  // that holds results, a checkpoint or a lock; DIR's own lock is then the sweep's.
  std::set<std::string> runs;
  for (auto it = fs::recursive_directory_iterator(folder, fs::directory_options::skip_permission_denied, error);
       !error && it != fs::recursive_directory_iterator(); it.increment(error)) {
    if (!it->is_directory(error)) continue;
    if (it->path().filename() == kSlurmFolderName || it.depth() > 4) {
      it.disable_recursion_pending();
      continue;
    }
    if (holds_run_files(it->path())) runs.insert(it->path().lexically_relative(folder).generic_string());
  }
  const bool single_run = runs.empty() && holds_run_files(folder);
  const pid_t owner = runs.empty() ? 0 : io::folder_lock_holder(folder);
  const std::map<std::string, std::string> submitted = submitted_cases(folder);
  for (const auto& [case_folder, job] : submitted) runs.insert(case_folder);
  std::string squeue_problem;
  const std::map<std::string, std::string> queued = submitted.empty() ? std::map<std::string, std::string>{}
                                                                       : queued_job_states(squeue_problem);
  if (single_run) runs.insert(".");

  std::vector<std::tuple<std::string, RunFolderReport, std::string>> rows;
  std::map<std::string, int> counts;
  std::size_t name_width = 4;
  for (const std::string& name : runs) {
    const fs::path run_folder = name == "." ? folder : folder / name;
    RunFolderReport report =
        fs::is_directory(run_folder, error) ? describe_run_folder(run_folder) : RunFolderReport{"not started", ""};
    std::string slurm;
    if (const auto found = submitted.find(name); found != submitted.end()) {
      const auto state = queued.find(found->second);
      // Not listed: the controller has forgotten the job (it ended a while ago), unless squeue failed.
      const std::string unlisted = squeue_problem.empty() ? "ended" : "state unknown";
      slurm = "slurm " + found->second + " " + (state != queued.end() ? state->second : unlisted);
      if (report.state == "not started" && state != queued.end() && state->second == "PENDING") report.state = "queued";
      if (report.state == "not started" && squeue_problem.empty() &&
          (state == queued.end() || !still_active(state->second))) {
        report.detail = "its SLURM job ended without starting it: see " +
                        (folder / kSlurmFolderName / (found->second + ".out")).string();
      }
    }
    ++counts[report.state];
    // A single run is listed by its folder's name.
    fs::path shown = name == "." ? fs::absolute(folder).lexically_normal() : fs::path(name);
    if (shown.filename().empty()) shown = shown.parent_path();
    const std::string shown_name = shown.filename().empty() ? name : shown.filename().string();
    name_width = std::max(name_width, shown_name.size());
    rows.emplace_back(name == "." ? shown_name : name, std::move(report), std::move(slurm));
  }
  std::string summary;
  for (const auto& [state, count] : counts) {
    summary += (summary.empty() ? "" : ", ") + std::to_string(count) + " " + state;
  }
  std::printf("cellspread status: %s: %zu run%s%s%s%s\n", folder.string().c_str(), rows.size(),
              rows.size() == 1 ? "" : "s", summary.empty() ? "" : " (", summary.c_str(), summary.empty() ? "" : ")");
  if (owner != 0) {
    std::printf("  the folder is held by pid %d (a sweep or figures command running here)\n", static_cast<int>(owner));
  }
  if (!squeue_problem.empty()) std::printf("  SLURM states unknown: %s\n", squeue_problem.c_str());
  for (const auto& [name, report, slurm] : rows) {
    std::string line = formatted("  %-*s  %-12s", static_cast<int>(name_width), name.c_str(), report.state.c_str());
    if (!report.detail.empty()) line += "  " + report.detail;
    if (!slurm.empty()) line += "  [" + slurm + "]";
    std::printf("%s\n", line.c_str());
  }
  return 0;
}

}  // namespace cellspread
