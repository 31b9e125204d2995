// cellspread: the command line of the toolkit.
//   cellspread --version
//   cellspread params [STUDY [--case NAME]] [--set section.key=value]... [--json] [--describe [--markdown]] [--list]
//   cellspread params DIR/results.h5 | DIR/checkpoint.h5   (what produced a run)
//   cellspread run [STUDY] [--set section.key=value]... [--out DIR] [--overwrite] [--force] [--quiet]
//   cellspread run --resume DIR [STUDY [--set ...]] [--allow-version-change] [--quiet]
//   cellspread run SWEEP_STUDY [-j N] [--out DIR]   (every [[sweep]] case into DIR/<case>)
//   cellspread run SWEEP_STUDY --case NAME [...]    (one case, as the sweep runs it)
//   cellspread run SWEEP_STUDY --scheduler slurm [--partition P] [--time T] [--sbatch-arg ARG]... [--threads-per-task N] [-j N]
//                                                   (the cases as one SLURM job array)
//   cellspread run STUDY --slurm-task --out DIR     (what each task of that array runs)
//   cellspread figures [--fidelity quick|paper|converged] [--out DIR] [-j N] [--only all|paper|speed|fig7..fig12]   (Figs. 7-12, speed charts, REPORT.md)
//   cellspread figures --scheduler slurm [...]      (every run submitted, then the drawing as a job after them)
//   cellspread status DIR                           (each run of a folder: complete, running, checkpointed, failed)
// Exit codes: 0 success (also: resuming a run that is already complete), 2 bad input (one
// line on stderr naming file, line and key; also an output folder another process owns, or
// one that holds a run and no --overwrite), 4 a run that failed (its last good state
// written), 5 writing the results failed (a full disk, a quota: the last checkpoint and
// published results.h5 intact), 130 / 143 a run stopped by SIGINT / SIGTERM (checkpoint
// written, or nothing when stopped before its first output; 128 + signal number, as a shell
// reports it), 1 an internal error.

#include "io/hdf5.hpp"
#include "scene/report.hpp"
#include "io/results.hpp"
#include "scene/derived_physics.hpp"
#include "params/study.hpp"
#include "cli/figures.hpp"
#include "scene/interrupt.hpp"
#include "scene/run.hpp"
#include "cli/sweep.hpp"
#include "util/errors.hpp"
#include "util/fpe.hpp"
#include "util/version.hpp"

#include <CLI/CLI.hpp>

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <optional>

namespace {

struct StudyArguments {
  std::string study;
  std::vector<std::string> overrides;
};

void add_study_arguments(CLI::App& command, StudyArguments& arguments) {
  command.add_option("study", arguments.study,
                     "study file (TOML); default: the embedded default study")
      ->type_name("STUDY");
  command.add_option("--set,-s", arguments.overrides,
                     "override one parameter, section.key=value (repeatable)")
      ->type_name("KEY=VALUE")
      ->take_all();
}

/// A loaded study, its notes (a replaced key read, say) printed first, one line each on stderr.
cellspread::Study with_notes_printed(cellspread::Study study) {
  for (const std::string& note : study.notes) std::fprintf(stderr, "cellspread: note: %s\n", note.c_str());
  return study;
}

cellspread::Study load(const StudyArguments& arguments) {
  return with_notes_printed(cellspread::load_study(
      arguments.study.empty() ? cellspread::default_study_name() : arguments.study, arguments.overrides));
}

std::string study_path(const StudyArguments& arguments) {
  return arguments.study.empty() ? cellspread::default_study_name() : arguments.study;
}

/// The study with one sweep case's overrides applied after the command line's.
cellspread::Study load_case(const StudyArguments& arguments, const std::string& case_name) {
  const cellspread::Study study = cellspread::load_study(study_path(arguments), arguments.overrides);
  for (const cellspread::SweepCase& sweep_case : study.sweep) {
    if (sweep_case.name != case_name) continue;
    std::vector<std::string> overrides = arguments.overrides;
    overrides.insert(overrides.end(), sweep_case.overrides.begin(), sweep_case.overrides.end());
    return with_notes_printed(cellspread::load_study(study_path(arguments), overrides));
  }
  std::string names;
  for (const cellspread::SweepCase& sweep_case : study.sweep) names += (names.empty() ? "" : ", ") + sweep_case.name;
  throw cellspread::InputError(study_path(arguments) + ": --case " + case_name + ": no such sweep case" +
                               (names.empty() ? std::string(" (the study declares no [[sweep]])") : " (cases: " + names + ")"));
}

bool given(const StudyArguments& arguments) { return !arguments.study.empty() || !arguments.overrides.empty(); }

/// `params FILE.h5`: what produced a results or checkpoint file, then its resolved parameters
/// and what they imply, as `params STUDY` prints them.
int print_stored_study(const StudyArguments& arguments, bool as_json) {
  if (!arguments.overrides.empty()) {
    throw cellspread::InputError(arguments.study + ": --set cannot change a stored run's parameters");
  }
  cellspread::Study study;
  std::string provenance;
  try {
    const auto file = cellspread::io::H5File::open_read_only(arguments.study);
    study = cellspread::io::read_study_metadata(file);
    provenance = cellspread::io::provenance_text(file);
  } catch (const std::runtime_error& error) {
    throw cellspread::InputError(arguments.study + ": not a cellspread results or checkpoint file (" + error.what() + ")");
  }
  // A stored study is checked as a study file is: a damaged or forged file cannot make this
  // command build meshes the machine cannot hold.
  cellspread::check_stored_study(study, arguments.study);
  cellspread::check_mesh_memory(study, false);
  const cellspread::DerivedPhysics derived = cellspread::derive_physics(study);
  if (as_json) {
    std::cout << cellspread::study_report_json(study, derived).dump();
  } else {
    std::cout << "provenance\n" << provenance << "\n" << cellspread::study_report_text(study, derived);
  }
  return 0;
}

/// Whether an option was given on the command line with an empty value (`--out ''`).
bool given_empty(const CLI::App& command, const std::string& option, const std::string& value) {
  return command.count(option) > 0 && value.empty();
}

/// The SLURM options of `run` and `figures`, as the command line gives them.
struct SchedulerArguments {
  std::string scheduler = "local";
  cellspread::SlurmOptions slurm;
};

void add_scheduler_arguments(CLI::App& command, SchedulerArguments& arguments) {
  command.add_option("--scheduler", arguments.scheduler,
                     "local: run here, -j N at once (default); slurm: submit to SLURM with sbatch (one job array, "
                     "one task per run)")
      ->type_name("local|slurm")
      ->check(CLI::IsMember({"local", "slurm"}));
  command.add_option("--partition", arguments.slurm.partition, "with --scheduler slurm: sbatch --partition")
      ->type_name("P");
  command.add_option("--time", arguments.slurm.time_limit,
                     "with --scheduler slurm: each task's time limit (sbatch --time, e.g. 4:00:00); a task is sent "
                     "SIGTERM 60 s before it, checkpoints and requeues itself")
      ->type_name("T");
  command.add_option("--sbatch-arg", arguments.slurm.sbatch_arguments,
                     "with --scheduler slurm: one more sbatch option, as --sbatch-arg=--qos=long (repeatable)")
      ->type_name("ARG")
      ->allow_extra_args(false);
  command.add_option("--threads-per-task", arguments.slurm.threads_per_task,
                     "with --scheduler slurm: threads of each run (sbatch --cpus-per-task; default 1)")
      ->type_name("N")
      ->check(CLI::Range(1, 1024));
}

/// Refuses SLURM options without --scheduler slurm, and --scheduler slurm without sbatch;
/// fills in sbatch's path and the -j limit. Returns whether the runs go to SLURM.
bool resolve_scheduler(const CLI::App& command, SchedulerArguments& arguments, int jobs) {
  if (arguments.scheduler != "slurm") {
    for (const char* option : {"--partition", "--time", "--sbatch-arg", "--threads-per-task"}) {
      if (command.count(option) > 0) {
        throw cellspread::InputError(std::string(option) + ": only with --scheduler slurm");
      }
    }
    return false;
  }
  for (const auto& [option, value] : {std::pair<const char*, const std::string*>{"--partition", &arguments.slurm.partition},
                                      {"--time", &arguments.slurm.time_limit}}) {
    if (given_empty(command, option, *value)) throw cellspread::InputError(std::string(option) + " '': an empty value");
  }
  arguments.slurm.sbatch = cellspread::find_sbatch("--scheduler slurm");
  // -j N given with SLURM: at most N tasks of an array run at once (sbatch --array=...%N).
  arguments.slurm.max_running = command.count("--jobs") > 0 ? jobs : 0;
  return true;
}

namespace fs = std::filesystem;

/// `run STUDY --slurm-task --out OUT`: one task of a --scheduler slurm job array. Case
/// $SLURM_ARRAY_TASK_ID of the study's [[sweep]] list (a study without cases: the study) into
/// OUT/<case> (OUT), decided now as a local sweep decides when it launches a case: complete,
/// nothing to do; a checkpoint, resume; else start. Its output goes to the case's log.
int run_slurm_task(const StudyArguments& arguments, cellspread::RunOptions options) {
  if (options.output_folder.empty()) throw cellspread::InputError("--slurm-task: needs --out DIR (the sweep's folder)");
  const cellspread::Study study = load(arguments);
  const fs::path out = options.output_folder;
  fs::path case_folder = out;
  std::string case_name;
  if (!study.sweep.empty()) {
    const char* task = std::getenv("SLURM_ARRAY_TASK_ID");
    const std::string text = task ? task : "";
    if (text.empty() || text.find_first_not_of("0123456789") != std::string::npos || text.size() > 9 ||
        std::stoul(text) >= study.sweep.size()) {
      throw cellspread::InputError("--slurm-task: SLURM_ARRAY_TASK_ID is '" + text + "', expected a case number 0 ... " +
                                   std::to_string(study.sweep.size() - 1) +
                                   " (what a task of a --scheduler slurm job array runs)");
    }
    case_name = study.sweep[std::stoul(text)].name;
    case_folder = out / case_name;
  }
  // The case's log where a local sweep writes it; SLURM's own output keeps what came before.
  const fs::path log = case_folder.string() + ".log";
  const int log_fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
  if (log_fd < 0) throw cellspread::InputError(log.string() + ": cannot open the case's log (" + std::strerror(errno) + ")");
  std::fflush(stdout);
  std::fflush(stderr);
  ::dup2(log_fd, STDOUT_FILENO);
  ::dup2(log_fd, STDERR_FILENO);
  ::close(log_fd);
  const cellspread::CaseAction action = cellspread::sweep_case_action(case_folder.string());
  const char* array_job = std::getenv("SLURM_ARRAY_JOB_ID");
  const char* task = std::getenv("SLURM_ARRAY_TASK_ID");
  const char* restarts = std::getenv("SLURM_RESTART_COUNT");
  std::printf("cellspread: SLURM job %s_%s (restart %s): %s\n", array_job ? array_job : "?", task ? task : "?",
              restarts ? restarts : "0", cellspread::case_action_name(action));
  std::fflush(stdout);
  switch (action) {
    case cellspread::CaseAction::skip_complete:
      return 0;
    case cellspread::CaseAction::resume: {
      const cellspread::Study given = case_name.empty() ? study : load_case(arguments, case_name);
      options.output_folder.clear();
      return cellspread::resume_run(case_folder.string(), given, options);
    }
    case cellspread::CaseAction::skip_failed:
    case cellspread::CaseAction::start:
      break;
  }
  const cellspread::Study case_study = case_name.empty() ? study : load_case(arguments, case_name);
  if (case_study.parameters.time.allow_unstable) cellspread::disable_fpe_traps();
  options.output_folder = case_folder.string();
  return cellspread::run_study(case_study, options);
}

/// One line on stderr, every control character escaped: what every refusal and failure prints.
void print_error(const char* kind, const char* message) {
  std::fprintf(stderr, "cellspread: %s: %s\n", kind, cellspread::one_line(message).c_str());
}


}  // namespace

/// Opens /dev/null on any of stdin, stdout and stderr that the caller closed: otherwise the
/// results file opened next would get that descriptor, and progress output would be written
/// into it.
void ensure_standard_streams() {
  for (int fd = 0; fd <= 2; ++fd) {
    if (::fcntl(fd, F_GETFD) >= 0 || errno != EBADF) continue;
    const int opened = ::open("/dev/null", fd == 0 ? O_RDONLY : O_WRONLY);
    if (opened >= 0 && opened != fd) {
      ::dup2(opened, fd);
      ::close(opened);
    }
  }
}

int main(int argc, char** argv) {
  ensure_standard_streams();
  cellspread::enable_fpe_traps();  // Debug builds (CELLSPREAD_TRAP_FPE): SIGFPE on 0/0, x/0
  // A file-size limit (ulimit -f) then fails the write (EFBIG), which the run reports, instead
  // of killing the process mid-write.
  std::signal(SIGXFSZ, SIG_IGN);
  // `run`: from here on SIGINT / SIGTERM only ask the run to stop; before its first output it
  // leaves nothing, after it a checkpoint (scene/interrupt.hpp). Installed before the command line
  // is read, and the signals a parent held while this process started (a sweep's case,
  // cli/process_pool.hpp) released only then, so a stop that came during the start is recorded.
  // Kept until the process exits: a late signal after the run has written its checkpoint must not
  // kill it with the default action.
  const bool run_command = argc > 1 && std::string(argv[1]) == "run";
  if (run_command) cellspread::install_interrupt_handlers_for_process();
  cellspread::release_held_interrupts();
  CLI::App app{"cellspread: explicit Lagrangian finite elements for cell spreading on elastic "
               "substrates (Fan & Li model). Units are SI."};
  app.set_version_flag("--version", cellspread::version_string());
  app.require_subcommand(1);

  StudyArguments params_arguments;
  bool as_json = false;
  bool describe = false;
  bool markdown = false;
  bool list = false;
  CLI::App* params = app.add_subcommand(
      "params", "print a study's resolved parameters and what they imply (angles, gaps, time steps, warnings)");
  add_study_arguments(*params, params_arguments);
  params->add_flag("--json", as_json, "machine-readable report");
  params->add_flag("--describe", describe, "list every parameter with unit, default, range and equation");
  params->add_flag("--markdown", markdown, "with --describe: as the Markdown page reference/parameters.md");
  params->add_flag("--list", list, "list the studies compiled into the program");
  std::string params_case_name;
  params->add_option("--case", params_case_name, "the study with one [[sweep]] case's overrides applied")
      ->type_name("NAME");
  bool params_force = false;
  params->add_flag("--force", params_force,
                   "report a study past the resource checks (memory, more than 1e8 steps or 1e5 snapshots)");

  StudyArguments run_arguments;
  cellspread::RunOptions run_options;
  CLI::App* run = app.add_subcommand("run", "run a study and write results.h5 + results.xdmf");
  add_study_arguments(*run, run_arguments);
  run->add_option("--out,-o", run_options.output_folder, "output folder (default runs/<study name>)")
      ->type_name("DIR");
  run->add_flag("--quiet,-q", run_options.quiet, "no progress output");
  run->add_flag("--overwrite", run_options.overwrite,
                "reuse an output folder that holds a complete run or a checkpoint (its files are replaced)");
  run->add_flag("--force", run_options.force,
                "run past the resource checks (memory, disk, more than 1e8 steps or 1e5 snapshots)");
  run->add_flag("--allow-version-change", run_options.allow_version_change,
                "resume a checkpoint written by another cellspread version (recorded in provenance)");
  std::string case_name;
  run->add_option("--case", case_name, "run one [[sweep]] case of the study (what a sweep's processes run)")
      ->type_name("NAME");
  int jobs = 1;
  run->add_option("--jobs,-j", jobs, "sweep cases running at once (a study with [[sweep]] cases)")
      ->type_name("N")
      ->check(CLI::Range(1, 256));
  SchedulerArguments run_scheduler;
  add_scheduler_arguments(*run, run_scheduler);
  bool slurm_task = false;
  run->add_flag("--slurm-task", slurm_task,
                "what a task of a --scheduler slurm job array runs: case $SLURM_ARRAY_TASK_ID into --out DIR/<case>, "
                "skipped when complete, resumed from its checkpoint, else started");
  std::string resume_folder;
  run->add_option("--resume", resume_folder,
                  "continue the run in DIR from DIR/checkpoint.h5 (a STUDY given too must match it)")
      ->type_name("DIR");

  cellspread::FiguresOptions figures_options;
  std::string fidelity = "quick";
  CLI::App* figures = app.add_subcommand(
      "figures", "run the Fig. 7-9 study and the Fig. 10-12 sweep (complete runs skipped), draw the figures "
                 "and write REPORT.md");
  figures->add_option("--fidelity", fidelity,
                      "quick: the coarse-mesh studies (minutes); paper: the paper's meshes (hours); converged: the "
                      "refinement series behind the error bars and their tables (37 min at -j 2)")
      ->check(CLI::IsMember({"quick", "paper", "converged"}))
      ->capture_default_str();
  figures->add_option("--out,-o", figures_options.output_folder,
                      "folder for data/, figures/ and REPORT.md (default: paper/ of the source tree)")
      ->type_name("DIR");
  figures->add_option("--jobs,-j", figures_options.jobs, "runs at once, each on one thread")
      ->type_name("N")
      ->check(CLI::Range(1, 256));
  figures->add_option("--set,-s", figures_options.overrides,
                      "override one parameter in every run, section.key=value (repeatable; for short smoke runs)")
      ->type_name("KEY=VALUE")
      ->take_all();
  figures->add_flag("--draw-only", figures_options.draw_only, "no runs: draw and report from what DIR/data holds");
  SchedulerArguments figures_scheduler;
  add_scheduler_arguments(*figures, figures_scheduler);
  std::string figures_part = "all";
  figures->add_option("--only", figures_part,
                      "all (default); paper: Figs. 7-12 only; speed: the speed charts only (studies/speed/); "
                      "beyond: the crawling and durotaxis studies only (studies/crawl*.toml, durotaxis*.toml); "
                      "fig7 ... fig12: one figure, its runs and its drawing alone")
      ->type_name("PART");

  std::string status_folder;
  CLI::App* status = app.add_subcommand(
      "status", "list each run of a folder (a run, a sweep, the figures' output): complete, running (t / t_end, "
                "steps per second), checkpointed, failed (the reason), for local and SLURM runs alike");
  status->add_option("folder", status_folder, "the run or sweep folder")->type_name("DIR")->required();

  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    print_error("error", (std::string(e.what()) + " (see cellspread --help)").c_str());
    return 2;
  }
  // A run named elsewhere than as the first argument gets its handlers here.
  if (run->parsed() && !run_command) cellspread::install_interrupt_handlers_for_process();

  try {
    for (CLI::App* command : {params, run}) {
      if (command->parsed() && given_empty(*command, "study", command == params ? params_arguments.study : run_arguments.study)) {
        throw cellspread::InputError("'': an empty study file name");
      }
    }
    if ((params->parsed() && given_empty(*params, "--case", params_case_name)) ||
        (run->parsed() && given_empty(*run, "--case", case_name))) {
      throw cellspread::InputError("--case '': an empty case name");
    }
    if (params->parsed()) {
      if (describe) {
        std::cout << (markdown ? cellspread::describe_parameters_markdown() : cellspread::describe_parameters());
        return 0;
      }
      if (list) {
        for (const std::string& name : cellspread::embedded_study_names()) std::cout << "embedded:" << name << "\n";
        return 0;
      }
      if (!params_arguments.study.empty() && cellspread::io::is_hdf5_file(params_arguments.study)) {
        return print_stored_study(params_arguments, as_json);
      }
      if (params_arguments.study.size() > 3 &&
          params_arguments.study.compare(params_arguments.study.size() - 3, 3, ".h5") == 0) {
        throw cellspread::InputError(params_arguments.study + ": not an HDF5 file (a results.h5 or checkpoint.h5 " +
                                     "that was damaged or never finished?)");
      }
      const cellspread::Study study =
          params_case_name.empty() ? load(params_arguments) : load_case(params_arguments, params_case_name);
      cellspread::check_mesh_memory(study, params_force);
      const cellspread::DerivedPhysics derived = cellspread::derive_physics(study);
      cellspread::check_run_resources(study, derived, {}, params_force);
      if (as_json) {
        std::cout << cellspread::study_report_json(study, derived).dump();
      } else {
        std::cout << cellspread::study_report_text(study, derived);
      }
      return 0;
    }
    if (status->parsed()) {
      if (status_folder.empty()) throw cellspread::InputError("'': an empty folder name");
      return cellspread::print_status(status_folder);
    }
    if (figures->parsed()) {
      if (resolve_scheduler(*figures, figures_scheduler, figures_options.jobs)) {
        if (figures_options.draw_only) {
          throw cellspread::InputError("--scheduler slurm: --draw-only draws here and submits nothing; drop one of them");
        }
        figures_options.slurm = figures_scheduler.slurm;
      }
      figures_options.fidelity = cellspread::parse_fidelity(fidelity);
      figures_options.only = cellspread::parse_figures_part(figures_part);
      std::error_code error;
      figures_options.executable = std::filesystem::read_symlink("/proc/self/exe", error).string();
      if (error) figures_options.executable = argv[0];
      return cellspread::make_figures(figures_options);
    }
    if (run->parsed() && given_empty(*run, "--out", run_options.output_folder)) {
      throw cellspread::InputError("--out '': an empty output folder name");
    }
    if (run->parsed() && given_empty(*run, "--resume", resume_folder)) {
      throw cellspread::InputError("--resume '': an empty run folder name");
    }
    const bool to_slurm = run->parsed() && resolve_scheduler(*run, run_scheduler, jobs);
    if (to_slurm && (slurm_task || !case_name.empty() || !resume_folder.empty())) {
      throw cellspread::InputError(std::string("--scheduler slurm: submits a whole sweep; ") +
                                   (slurm_task ? "--slurm-task is what its tasks run"
                                    : !case_name.empty() ? "drop --case (a complete case is skipped anyway)"
                                                         : "drop --resume (checkpointed cases are resumed anyway)"));
    }
    if (run->parsed() && slurm_task) {
      if (!case_name.empty() || !resume_folder.empty()) {
        throw cellspread::InputError("--slurm-task: takes the case from SLURM_ARRAY_TASK_ID; drop --case and --resume");
      }
      return run_slurm_task(run_arguments, run_options);
    }
    if (run->parsed() && !resume_folder.empty()) {
      if (!run_options.output_folder.empty()) {
        throw cellspread::InputError("--out " + run_options.output_folder + ": --resume DIR writes to DIR; drop --out");
      }
      std::optional<cellspread::Study> study;
      if (!case_name.empty()) {
        study = load_case(run_arguments, case_name);
      } else if (given(run_arguments)) {
        study = load(run_arguments);
      }
      return cellspread::resume_run(resume_folder, study, run_options);
    }
    if (run->parsed()) {
      const cellspread::Study study = case_name.empty() ? load(run_arguments) : load_case(run_arguments, case_name);
      if (case_name.empty() && !study.sweep.empty()) {
        cellspread::SweepOptions sweep;
        std::error_code error;
        sweep.executable = std::filesystem::read_symlink("/proc/self/exe", error).string();
        if (error) sweep.executable = argv[0];
        sweep.study_path = study_path(run_arguments);
        sweep.overrides = run_arguments.overrides;
        sweep.output_folder = run_options.output_folder;
        sweep.jobs = jobs;
        sweep.quiet = run_options.quiet;
        sweep.force = run_options.force;
        if (to_slurm) return cellspread::submit_sweep_to_slurm(study, sweep, run_scheduler.slurm);
        return cellspread::run_sweep(study, sweep);
      }
      if (to_slurm) {
        throw cellspread::InputError(study.source + ": --scheduler slurm submits a study's [[sweep]] cases and this " +
                                     "study declares none; run it without --scheduler");
      }
      // A deliberately unstable run blows up into inf/NaN, which the integrator catches.
      if (study.parameters.time.allow_unstable) cellspread::disable_fpe_traps();
      return cellspread::run_study(study, run_options);
    }
  } catch (const cellspread::InputError& e) {
    print_error("error", e.what());
    return 2;
  } catch (const cellspread::OutputFailure& e) {
    print_error("error", e.what());
    // Leave without HDF5's exit-time clean-up: after a failed write its caches still hold the
    // data it could not write, and flushing them again at exit may crash. The results and the
    // checkpoint on disk are the complete files the run published.
    std::fflush(stdout);
    std::fflush(stderr);
    std::_Exit(5);
  } catch (const std::exception& e) {
    print_error("internal error", e.what());
    return 1;
  }
  return 0;
}
