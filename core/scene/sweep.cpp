#include "scene/sweep.hpp"

#include "io/checkpoint.hpp"
#include "io/folder_lock.hpp"
#include "io/run_output.hpp"
#include "params/derived.hpp"
#include "params/schema.hpp"
#include "scene/dynamics.hpp"
#include "scene/interrupt.hpp"
#include "scene/run.hpp"
#include "util/errors.hpp"

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <thread>

extern char** environ;

namespace cellspread {

namespace fs = std::filesystem;

namespace {

struct RunningCase {
  std::size_t index = 0;
  CaseAction action = CaseAction::start;
  std::chrono::steady_clock::time_point started;
};

}  // namespace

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

/// Starts one case with stdout and stderr into `log`. Returns its pid.
pid_t spawn_logged(const std::vector<std::string>& arguments, const fs::path& log) {
  // Opened here, not by the child: a log that cannot be written is named as such.
  const int log_fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
  if (log_fd < 0) throw InputError(log.string() + ": cannot open the case's log (" + std::strerror(errno) + ")");
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_adddup2(&actions, log_fd, STDOUT_FILENO);
  posix_spawn_file_actions_adddup2(&actions, log_fd, STDERR_FILENO);
  std::vector<char*> argv;
  for (const std::string& argument : arguments) argv.push_back(const_cast<char*>(argument.c_str()));
  argv.push_back(nullptr);
  pid_t pid = 0;
  const int error = posix_spawn(&pid, arguments[0].c_str(), &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  ::close(log_fd);
  if (error != 0) throw std::runtime_error("cannot start " + arguments[0] + ": " + std::strerror(error));
  return pid;
}

int exit_code_of(int wait_status) {
  if (WIFEXITED(wait_status)) return WEXITSTATUS(wait_status);
  if (WIFSIGNALED(wait_status)) return 128 + WTERMSIG(wait_status);
  return 1;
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

int run_sweep(const Study& study, const SweepOptions& options) {
  if (study.sweep.empty()) throw InputError(study.source + ": no [[sweep]] cases to run");
  if (options.jobs < 1) throw InputError("-j " + std::to_string(options.jobs) + ": expected at least 1");
  const fs::path folder = options.output_folder.empty() ? fs::path(default_output_folder(study)) : fs::path(options.output_folder);
  check_output_folder(folder);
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
        check_mesh_memory(case_study, options.force);
        const DerivedPhysics derived = derive_physics(case_study.parameters);
        check_run_resources(case_study, derived, case_folder, options.force);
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
  std::error_code error;
  fs::create_directories(folder, error);
  if (error) throw InputError(folder.string() + ": cannot create output folder (" + error.message() + ")");
  const io::FolderLock lock(folder);

  std::map<pid_t, RunningCase> running;
  std::vector<int> exit_codes(study.sweep.size(), -1);
  std::size_t next = 0;
  std::optional<std::size_t> stopped_by;  // the case that could not start
  std::string start_problem;              // why it could not be started, when the sweep could not start it
  const auto start_time = std::chrono::steady_clock::now();
  const auto say = [&](const char* format, auto... values) {
    if (!options.quiet) {
      std::printf(format, values...);
      std::fflush(stdout);
    }
  };
  const auto stop_the_others = [&] {
    for (const auto& [child, info] : running) kill(child, SIGTERM);
  };
  say("cellspread: sweep of %zu cases into %s, %d at a time (logs: %s/<case>.log)\n", study.sweep.size(),
      folder.string().c_str(), options.jobs, folder.string().c_str());

  while (next < study.sweep.size() || !running.empty()) {
    while (!requested_interrupt() && !stopped_by && next < study.sweep.size() &&
           static_cast<int>(running.size()) < options.jobs) {
      const SweepCase& sweep_case = study.sweep[next];
      const fs::path case_folder = folder / sweep_case.name;
      const CaseAction action = sweep_case_action(case_folder.string());
      say("  [%zu/%zu] %s: %s\n", next + 1, study.sweep.size(), sweep_case.name.c_str(), case_action_name(action));
      if (action == CaseAction::skip_complete) {
        exit_codes[next++] = 0;
        continue;
      }
      try {
        const pid_t pid = spawn_logged(sweep_case_arguments(options, sweep_case, case_folder, action),
                                       folder / (sweep_case.name + ".log"));
        running[pid] = RunningCase{next, action, std::chrono::steady_clock::now()};
      } catch (const std::runtime_error& problem) {
        exit_codes[next] = 2;
        stopped_by = next;
        start_problem = problem.what();
        stop_the_others();
      }
      ++next;
    }
    if (running.empty()) break;
    int status = 0;
    const pid_t pid = waitpid(-1, &status, 0);
    if (pid < 0) {
      if (errno == EINTR) {
        // SIGTERM sent to the sweep alone: pass it on (a terminal's SIGINT reached them already).
        for (const auto& [child, info] : running) kill(child, requested_interrupt());
        continue;
      }
      throw std::runtime_error(std::string("waitpid: ") + std::strerror(errno));
    }
    const auto found = running.find(pid);
    if (found == running.end()) continue;
    const RunningCase info = found->second;
    running.erase(found);
    exit_codes[info.index] = exit_code_of(status);
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - info.started).count();
    say("  %s: exit %d after %.1f s%s\n", study.sweep[info.index].name.c_str(), exit_codes[info.index], seconds,
        exit_codes[info.index] == 0 ? "" : " (see its log)");
    if (cannot_start(exit_codes[info.index]) && !stopped_by) {
      stopped_by = info.index;
      stop_the_others();
    }
  }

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

}  // namespace cellspread
