#include "scene/sweep.hpp"

#include "io/checkpoint.hpp"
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
#include <map>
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
  arguments.push_back("--quiet");
  return arguments;
}

/// Starts one case with stdout and stderr into `log`. Returns its pid.
pid_t spawn_logged(const std::vector<std::string>& arguments, const fs::path& log) {
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, log.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
  posix_spawn_file_actions_adddup2(&actions, STDOUT_FILENO, STDERR_FILENO);
  std::vector<char*> argv;
  for (const std::string& argument : arguments) argv.push_back(const_cast<char*>(argument.c_str()));
  argv.push_back(nullptr);
  pid_t pid = 0;
  const int error = posix_spawn(&pid, arguments[0].c_str(), &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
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
  if (keep_failed && status.rfind("failed", 0) == 0) return CaseAction::skip_failed;
  std::error_code error;
  if (fs::is_regular_file(folder / io::kCheckpointFileName, error)) return CaseAction::resume;
  return CaseAction::start;
}

int run_sweep(const Study& study, const SweepOptions& options) {
  if (study.sweep.empty()) throw InputError(study.source + ": no [[sweep]] cases to run");
  if (options.jobs < 1) throw InputError("-j " + std::to_string(options.jobs) + ": expected at least 1");
  // Every case must load before any runs: a typo in the last case costs nothing.
  for (const SweepCase& sweep_case : study.sweep) {
    std::vector<std::string> overrides = options.overrides;
    overrides.insert(overrides.end(), sweep_case.overrides.begin(), sweep_case.overrides.end());
    try {
      (void)load_study(options.study_path, overrides);
    } catch (const InputError& error) {
      throw InputError(std::string(error.what()) + " (sweep case '" + sweep_case.name + "' at " + sweep_case.where + ")");
    }
  }
  const fs::path folder = options.output_folder.empty() ? fs::path(default_output_folder(study)) : fs::path(options.output_folder);
  std::error_code error;
  fs::create_directories(folder, error);
  if (error) throw InputError(folder.string() + ": cannot create output folder (" + error.message() + ")");

  InterruptHandlers interrupts;
  std::map<pid_t, RunningCase> running;
  std::vector<int> exit_codes(study.sweep.size(), -1);
  std::size_t next = 0;
  const auto start_time = std::chrono::steady_clock::now();
  const auto say = [&](const char* format, auto... values) {
    if (!options.quiet) {
      std::printf(format, values...);
      std::fflush(stdout);
    }
  };
  say("cellspread: sweep of %zu cases into %s, %d at a time (logs: %s/<case>.log)\n", study.sweep.size(),
      folder.string().c_str(), options.jobs, folder.string().c_str());

  while (next < study.sweep.size() || !running.empty()) {
    while (!interrupts.requested() && next < study.sweep.size() && static_cast<int>(running.size()) < options.jobs) {
      const SweepCase& sweep_case = study.sweep[next];
      const fs::path case_folder = folder / sweep_case.name;
      const CaseAction action = sweep_case_action(case_folder.string());
      say("  [%zu/%zu] %s: %s\n", next + 1, study.sweep.size(), sweep_case.name.c_str(), case_action_name(action));
      if (action == CaseAction::skip_complete) {
        exit_codes[next++] = 0;
        continue;
      }
      const pid_t pid = spawn_logged(sweep_case_arguments(options, sweep_case, case_folder, action),
                                   folder / (sweep_case.name + ".log"));
      running[pid] = RunningCase{next++, action, std::chrono::steady_clock::now()};
    }
    if (running.empty()) break;
    int status = 0;
    const pid_t pid = waitpid(-1, &status, 0);
    if (pid < 0) {
      if (errno == EINTR) {
        // SIGTERM sent to the sweep alone: pass it on (a terminal's SIGINT reached them already).
        for (const auto& [child, info] : running) kill(child, interrupts.requested());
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
  }

  int failed = 0, unfinished = 0;
  for (const int code : exit_codes) {
    if (code < 0 || code >= 128) ++unfinished;
    else if (code != 0) ++failed;
  }
  const double total = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_time).count();
  if (interrupts.requested() || unfinished > 0) {
    std::printf("cellspread: sweep interrupted after %.1f s (%d cases unfinished); the same command resumes it\n", total,
                unfinished);
    return interrupted_exit_code(interrupts.requested() ? interrupts.requested() : SIGINT);
  }
  say("cellspread: sweep done in %.1f s: %zu cases, %d failed\n", total, study.sweep.size(), failed);
  return failed > 0 ? 4 : 0;
}

}  // namespace cellspread
