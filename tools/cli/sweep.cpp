#include "cli/sweep.hpp"

#include "cli/process_pool.hpp"

#include "io/checkpoint.hpp"
#include "io/folder_lock.hpp"
#include "io/run_output.hpp"
#include "scene/derived_physics.hpp"
#include "params/schema.hpp"
#include "scene/dynamics.hpp"
#include "scene/interrupt.hpp"
#include "scene/run.hpp"
#include "util/errors.hpp"

#include <unistd.h>

#include <chrono>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <set>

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

}  // namespace cellspread
