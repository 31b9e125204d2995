#include "cli/figures.hpp"

#include "cli/process_pool.hpp"
#include "cli/sweep.hpp"

#include "io/folder_lock.hpp"
#include "params/study.hpp"
#include "scene/interrupt.hpp"
#include "util/errors.hpp"


#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <optional>
#include <stdexcept>

namespace cellspread {

namespace fs = std::filesystem;

namespace {

/// One child `cellspread run` of the figures: what it is called in the log and how it starts.
struct RunTask {
  std::string label;
  std::vector<std::string> arguments;
  fs::path log;
  bool failure_expected = false;  ///< exit 4 (the run failed, its results written) is a result, not a failure
  std::size_t case_index = 0;     ///< the case's index in its study's [[sweep]] list (0 for a single run)
  fs::path folder;                ///< where the run writes
};

std::vector<std::string> with_overrides(std::vector<std::string> arguments, const std::vector<std::string>& overrides) {
  for (const std::string& assignment : overrides) arguments.insert(arguments.end(), {"--set", assignment});
  arguments.push_back("--quiet");
  return arguments;
}

/// The Fig. 7-9 run: one study into one folder, skipped / resumed / started as a sweep case is.
std::vector<RunTask> spreading_tasks(const FiguresOptions& options, const fs::path& study, const fs::path& folder) {
  const CaseAction action = sweep_case_action(folder.string());
  std::printf("  fig7_9: %s\n", action == CaseAction::skip_complete ? "complete, skipped"
                                : action == CaseAction::resume      ? "resuming from its checkpoint"
                                                                    : "starting");
  if (action == CaseAction::skip_complete) return {};
  std::vector<std::string> arguments = {options.executable, "run"};
  if (action == CaseAction::resume) {
    arguments.insert(arguments.end(), {"--resume", folder.string(), study.string()});
  } else {
    arguments.insert(arguments.end(), {study.string(), "--out", folder.string()});
  }
  RunTask task{"fig7_9", with_overrides(arguments, options.overrides), folder.string() + ".log", false, 0, folder};
  return {task};
}

/// One sweep study the figures run case by case: the Fig. 10-12 sweep, the speed charts' studies.
struct SweepStudy {
  std::string label;     ///< log prefix and the folder name under OUT/data (e.g. "fig10_12", "speed/stability_quick")
  fs::path study;
  fs::path folder;       ///< the cases go to folder/<case>/
  bool keep_failed = false;  ///< a failed case is a measurement: kept, not rerun; its exit 4 is no failure
  std::vector<std::string> overrides;  ///< the study's own --set (a refinement series' level), before the command line's
};

/// The --set of a sweep study's runs: its own, then the command line's.
std::vector<std::string> study_overrides(const FiguresOptions& options, const SweepStudy& sweep_study) {
  std::vector<std::string> overrides = sweep_study.overrides;
  overrides.insert(overrides.end(), options.overrides.begin(), options.overrides.end());
  return overrides;
}

/// A sweep study's cases, each as `run STUDY --case NAME` (the sweep's own command lines), so
/// that every study shares the -j slots with the Fig. 7-9 run instead of nesting a scheduler.
std::vector<RunTask> sweep_study_tasks(const FiguresOptions& options, const SweepStudy& sweep_study) {
  const std::vector<std::string> own_overrides = study_overrides(options, sweep_study);
  const Study study = load_study(sweep_study.study.string(), own_overrides);
  if (study.sweep.empty()) throw InputError(sweep_study.study.string() + ": no [[sweep]] cases (the figures run its cases)");
  SweepOptions sweep;
  sweep.executable = options.executable;
  sweep.study_path = sweep_study.study.string();
  sweep.overrides = own_overrides;
  std::vector<RunTask> tasks;
  for (std::size_t case_index = 0; case_index < study.sweep.size(); ++case_index) {
    const SweepCase& sweep_case = study.sweep[case_index];
    std::vector<std::string> overrides = own_overrides;
    overrides.insert(overrides.end(), sweep_case.overrides.begin(), sweep_case.overrides.end());
    try {
      (void)load_study(sweep_study.study.string(), overrides);  // a bad case fails here, before anything runs
    } catch (const InputError& error) {
      throw InputError(std::string(error.what()) + " (sweep case '" + sweep_case.name + "' at " + sweep_case.where + ")");
    }
    const fs::path case_folder = sweep_study.folder / sweep_case.name;
    const CaseAction action = sweep_case_action(case_folder.string(), sweep_study.keep_failed);
    const std::string label = sweep_study.label + "/" + sweep_case.name;
    std::printf("  %s: %s\n", label.c_str(), case_action_name(action));
    if (action == CaseAction::skip_complete || action == CaseAction::skip_failed) continue;
    RunTask task{label, sweep_case_arguments(sweep, sweep_case, case_folder, action),
                 sweep_study.folder / (sweep_case.name + ".log"), sweep_study.keep_failed, case_index, case_folder};
    tasks.push_back(std::move(task));
  }
  return tasks;
}

/// Runs the tasks `jobs` at a time (cli/process_pool.hpp). Returns the number that failed;
/// `interrupted` is set to the signal when SIGINT/SIGTERM arrived (the runs got it too and wrote
/// their checkpoints).
int run_tasks(const std::vector<RunTask>& tasks, int jobs, int& interrupted) {
  int failed = 0;
  PoolCallbacks callbacks;
  callbacks.launch = [&](std::size_t index) -> std::optional<ChildLaunch> {
    std::printf("  %s: running (log %s)\n", tasks[index].label.c_str(), tasks[index].log.string().c_str());
    std::fflush(stdout);
    return ChildLaunch{tasks[index].arguments, tasks[index].log};
  };
  callbacks.finished = [&](std::size_t index, int code, double seconds) {
    const RunTask& task = tasks[index];
    const bool expected = code == 4 && task.failure_expected;
    std::printf("  %s: exit %d after %.1f s%s\n", task.label.c_str(), code, seconds,
                code == 0 ? "" : expected ? " (the run failed: a measurement of this study)" : " (see its log)");
    std::fflush(stdout);
    if (code != 0 && !expected) ++failed;
    return false;
  };
  run_process_pool(tasks.size(), jobs, callbacks);
  interrupted = requested_interrupt();
  return failed;
}

/// Runs one drawing script in the foreground, its output on ours. Returns its exit code.
int run_script(const std::vector<std::string>& arguments) {
  std::string line;
  for (const std::string& argument : arguments) line += (line.empty() ? "" : " ") + argument;
  std::printf("  $ %s\n", line.c_str());
  std::fflush(stdout);
  pid_t pid = 0;
  try {
    pid = spawn_logged(arguments, {});
  } catch (const std::runtime_error&) {
    std::printf("  cannot start %s\n", arguments[0].c_str());
    return 127;
  }
  return wait_for_exit(pid);
}

/// The --only name of a part, as parse_figures_part reads it.
std::string part_name(FiguresPart part) {
  switch (part) {
    case FiguresPart::all: return "all";
    case FiguresPart::paper: return "paper";
    case FiguresPart::speed: return "speed";
    case FiguresPart::beyond: return "beyond";
    case FiguresPart::fig7: return "fig7";
    case FiguresPart::fig8: return "fig8";
    case FiguresPart::fig9: return "fig9";
    case FiguresPart::fig10: return "fig10";
    case FiguresPart::fig11: return "fig11";
    case FiguresPart::fig12: return "fig12";
  }
  return "all";
}

/// One study's runs for SLURM: its tasks (all of one study) and how each task runs.
struct StudySubmission {
  std::string label;          ///< "fig7_9", "fig10_12", "speed/stability_quick"
  fs::path study;
  fs::path out_folder;        ///< the --out of its tasks: the run's folder, or the sweep's
  bool failure_expected = false;
  std::vector<RunTask> tasks;
  std::vector<std::string> overrides;  ///< every task's --set (the study's own, then the command line's)
};

/// `figures --scheduler slurm`: every study's runs as one job array each, then the drawing as a
/// job after all of them (afterok; cancelled when one fails). Returns 0 once submitted.
int submit_figures_to_slurm(const FiguresOptions& options, const std::vector<StudySubmission>& submissions,
                            const fs::path& out, const char* fidelity_name, const std::string& part_name) {
  const SlurmOptions& slurm = *options.slurm;
  const fs::path slurm_folder = out / kSlurmFolderName;
  std::error_code error;
  fs::create_directories(slurm_folder, error);
  if (error) throw InputError(slurm_folder.string() + ": cannot create it (" + error.message() + ")");
  std::vector<std::string> case_folders;
  for (const StudySubmission& submission : submissions) {
    for (const RunTask& task : submission.tasks) {
      case_folders.push_back(fs::absolute(task.folder).lexically_normal().lexically_relative(out).generic_string());
    }
  }
  refuse_cases_still_on_slurm(out, case_folders);
  std::vector<std::string> run_jobs;
  std::size_t submitted_runs = 0;
  for (const StudySubmission& submission : submissions) {
    if (submission.tasks.empty()) continue;
    SweepOptions task_options;
    task_options.executable = options.executable;
    task_options.study_path = submission.study.string();
    task_options.overrides = submission.overrides;
    std::string name = submission.label;
    for (char& c : name) {
      if (c == '/') c = '_';
    }
    const fs::path script = slurm_folder / (name + ".sbatch");
    write_task_script(script, task_options, fs::absolute(submission.out_folder).lexically_normal().string(),
                      submission.failure_expected);
    std::vector<std::size_t> indices;
    std::vector<std::pair<std::size_t, fs::path>> task_folders;
    for (const RunTask& task : submission.tasks) {
      indices.push_back(task.case_index);
      task_folders.emplace_back(task.case_index, fs::absolute(task.folder).lexically_normal());
    }
    const std::string job = submit_job_array(slurm, script, indices, "cellspread-" + name, slurm_folder);
    record_submitted_cases(out, job, task_folders);
    std::printf("  %s: %zu run%s as SLURM job array %s\n", submission.label.c_str(), indices.size(),
                indices.size() == 1 ? "" : "s", job.c_str());
    run_jobs.push_back(job);
    submitted_runs += indices.size();
  }
  const fs::path draw_script = slurm_folder / "draw.sbatch";
  {
    std::string text =
        "#!/bin/bash\n"
        "# Written by cellspread figures --scheduler slurm: draws the figures and the report once every run\n"
        "# submitted with it ended well (sbatch --dependency=afterok).\n"
        "export OMP_NUM_THREADS=1\n"
        "exec " + shell_quoted(options.executable) + " figures --draw-only --fidelity " + fidelity_name + " --only " +
        part_name + " --out " + shell_quoted(out.string()) + "\n";
    const fs::path temporary = draw_script.string() + ".tmp";
    std::ofstream(temporary, std::ios::binary | std::ios::trunc) << text;
    fs::permissions(temporary, fs::perms::owner_all | fs::perms::group_read | fs::perms::others_read, error);
    fs::rename(temporary, draw_script, error);
    if (error) throw InputError(draw_script.string() + ": cannot write it (" + error.message() + ")");
  }
  // The drawing takes one core, whatever the runs asked for.
  SlurmOptions draw_slurm = slurm;
  draw_slurm.threads_per_task = 1;
  draw_slurm.max_running = 0;
  const std::string draw_job =
      submit_job_array(draw_slurm, draw_script, {0}, "cellspread-figures-draw", slurm_folder, run_jobs);
  std::string after, after_list;
  for (const std::string& job : run_jobs) {
    after += (after.empty() ? "" : ", ") + job;
    after_list += "," + job;
  }
  if (run_jobs.empty()) {
    std::printf("cellspread figures: every run is complete; submitted the drawing alone as job %s\n", draw_job.c_str());
  } else {
    std::printf("cellspread figures: submitted %zu run%s as job array%s %s, and the drawing as job %s after them "
                "(afterok: cancelled if a run fails)\n",
                submitted_runs, submitted_runs == 1 ? "" : "s", run_jobs.size() == 1 ? "" : "s", after.c_str(),
                draw_job.c_str());
  }
  std::printf("  follow: cellspread status %s   (or squeue -j %s%s)\n"
              "  figures and report in %s once job %s ends; its output: %s/%s_0.out\n",
              shell_quoted(out.string()).c_str(), draw_job.c_str(), after_list.c_str(), out.string().c_str(),
              draw_job.c_str(), slurm_folder.string().c_str(), draw_job.c_str());
  return 0;
}

}  // namespace

Fidelity parse_fidelity(const std::string& name) {
  if (name == "quick") return Fidelity::quick;
  if (name == "paper") return Fidelity::paper;
  if (name == "converged") return Fidelity::converged;
  throw InputError("--fidelity " + name + ": expected quick, paper or converged");
}

std::vector<ConvergenceStudy> convergence_studies() {
  return {{"fig12_mesh", "fig12_mesh.toml", {}},
          {"fig10_3d", "fig10_12_fast.toml", {}},
          {"fig10_twin/k4", "fig10_12_twin.toml", {"mesh.refinement=4"}},
          {"twin", "fig7_9_twin_convergence.toml", {}},
          {"twin_split", "fig7_9_twin_mesh_split.toml", {}},
          {"3d_vs_twin", "fig7_9_3d_vs_twin.toml", {}},
          {"fig10_twin/k2", "fig10_12_twin.toml", {"mesh.refinement=2"}},
          {"twin_director", "fig7_9_twin_director_convergence.toml", {}},
          {"fig10_twin/k1", "fig10_12_twin.toml", {"mesh.refinement=1"}}};
}

std::vector<TwinTable> twin_tables() {
  const std::vector<std::string> twin = {"k1", "k2", "k4", "k8"};
  return {{"twin", "twin", twin, "3d_vs_twin/paper"},
          {"twin/director", "twin_director", {"k1", "k2", "k4"}, ""},
          {"twin/split_cell", "twin_split", {"cell_k1", "cell_k2", "cell_k4"}, ""},
          {"twin/split_substrate", "twin_split", {"substrate_k2", "substrate_k4", "substrate_k8", "substrate_k16"}, ""},
          {"twin/3d_substrate2", "twin", twin, "3d_vs_twin/substrate2"},
          {"twin/3d_n14_substrate2", "twin", twin, "3d_vs_twin/n14_substrate2"}};
}

FigureStudies figure_studies(Fidelity fidelity) {
  if (fidelity == Fidelity::paper) {
    return {.spreading = "fig7_9_reference.toml",
            .stiffness = "fig10_12_stiffness.toml",
            .speed = {"speed/wp_droplet2d.toml", "speed/wp_spreading3d.toml", "speed/stability.toml",
                      "speed/scaling.toml"}};
  }
  return {.spreading = "fig7_9_spreading_quick.toml",
          .stiffness = "fig10_12_stiffness_quick.toml",
          .speed = {"speed/wp_droplet2d_quick.toml", "speed/wp_spreading3d_quick.toml", "speed/stability_quick.toml",
                    "speed/scaling_quick.toml"}};
}

std::vector<std::string> beyond_studies() {
  return {"crawl3d.toml", "durotaxis3d.toml", "crawl2d.toml", "durotaxis2d.toml"};
}

FiguresPart parse_figures_part(const std::string& name) {
  if (name == "all") return FiguresPart::all;
  if (name == "paper") return FiguresPart::paper;
  if (name == "speed") return FiguresPart::speed;
  if (name == "beyond") return FiguresPart::beyond;
  const std::pair<const char*, FiguresPart> figures[] = {{"fig7", FiguresPart::fig7},   {"fig8", FiguresPart::fig8},
                                                         {"fig9", FiguresPart::fig9},   {"fig10", FiguresPart::fig10},
                                                         {"fig11", FiguresPart::fig11}, {"fig12", FiguresPart::fig12}};
  for (const auto& [figure, part] : figures) {
    if (name == figure) return part;
  }
  throw InputError("--only " + name + ": expected all, paper, speed, beyond or one of fig7 ... fig12");
}

int make_figures(const FiguresOptions& options) {
  if (options.jobs < 1) throw InputError("-j " + std::to_string(options.jobs) + ": expected at least 1");
  const auto start_time = std::chrono::steady_clock::now();
  const fs::path source = options.source_folder.empty() ? fs::path(CELLSPREAD_SOURCE_DIR) : fs::path(options.source_folder);
  const fs::path out = options.output_folder.empty() ? source / "paper" : fs::path(options.output_folder);
  const fs::path data = out / "data";
  const fs::path figures = out / "figures";
  const FigureStudies studies = figure_studies(options.fidelity);
  const fs::path spreading_study = source / "studies" / studies.spreading;
  const fs::path stiffness_study = source / "studies" / studies.stiffness;
  const FiguresPart only = options.only;
  const bool converged = options.fidelity == Fidelity::converged;
  if (converged && only != FiguresPart::all) {
    throw InputError("--only " + part_name(only) + ": --fidelity converged runs its refinement series as one part (drop --only)");
  }
  const bool one_figure = only != FiguresPart::all && only != FiguresPart::paper && only != FiguresPart::speed &&
                          only != FiguresPart::beyond;
  const bool beyond_part = !converged && (only == FiguresPart::all || only == FiguresPart::beyond);
  const bool whole_paper = only == FiguresPart::all || only == FiguresPart::paper;
  const bool spreading_part = !converged && (!one_figure ? whole_paper
                                                         : only == FiguresPart::fig7 || only == FiguresPart::fig8 ||
                                                               only == FiguresPart::fig9);
  const bool stiffness_part = !converged && (!one_figure ? whole_paper : !spreading_part);
  const bool paper_part = spreading_part || stiffness_part;
  const bool speed_part = !converged && (only == FiguresPart::all || only == FiguresPart::speed);
  // The sweep studies: Figs. 10-12, then the speed charts', each case one task; or the
  // refinement series.
  std::vector<SweepStudy> sweep_studies;
  const fs::path series_data = data / "convergence";
  if (converged) {
    for (const ConvergenceStudy& series : convergence_studies()) {
      sweep_studies.push_back({"convergence/" + series.label, source / "studies" / series.study, series_data / series.label,
                               false, series.overrides});
    }
  }
  if (stiffness_part) sweep_studies.push_back({"fig10_12", stiffness_study, data / "fig10_12", false, {}});
  // The speed charts' studies and those beyond the paper (crawling, durotaxis), each under
  // OUT/data/<group>/<stem>: a case that failed (a stability limit, an element that folded) is a
  // result, kept and drawn to where it stopped.
  const auto add_kept_failures = [&](const std::string& group, const std::vector<std::string>& names) {
    for (const std::string& name : names) {
      const fs::path study = source / "studies" / name;
      const std::string label = group + "/" + study.stem().string();
      sweep_studies.push_back({label, study, data / label, true, {}});
    }
  };
  if (speed_part) add_kept_failures("speed", studies.speed);
  if (beyond_part) add_kept_failures("beyond", beyond_studies());
  std::vector<fs::path> needed;
  if (spreading_part) needed.push_back(spreading_study);
  for (const SweepStudy& sweep_study : sweep_studies) needed.push_back(sweep_study.study);
  for (const fs::path& study : needed) {
    if (!fs::is_regular_file(study)) throw InputError(study.string() + ": study not found (is the source tree there?)");
  }
  std::error_code error;
  if (options.draw_only) {
    // Nothing to draw from: say so and write nothing (no report of blank figures).
    bool any_results = false;
    if (fs::is_directory(data, error)) {
      for (auto it = fs::recursive_directory_iterator(data, error); !error && it != fs::recursive_directory_iterator();
           it.increment(error)) {
        if (it->path().filename() == "results.h5") {
          any_results = true;
          break;
        }
      }
    }
    if (!any_results) {
      throw InputError(data.string() + ": no runs to draw from (no results.h5 below it); run cellspread figures " +
                       "without --draw-only first");
    }
  }
  fs::create_directories(data, error);
  fs::create_directories(figures, error);
  if (error) throw InputError(out.string() + ": cannot create output folders (" + error.message() + ")");
  // One figures command that runs per folder: two would run the same cases and draw into the
  // same figures. Drawing alone (--draw-only) reads published results only and may go beside a
  // running one; the report and tables are replaced whole.
  std::optional<io::FolderLock> lock;
  if (!options.draw_only) lock.emplace(out);
  // Each run on one thread: -j N runs share N cores, and OpenMP teams on a shared core spin at
  // every barrier (BENCHMARKS.md: 20x slowdowns). A caller's explicit setting wins.
  setenv("OMP_NUM_THREADS", "1", 0);
  setenv("OMP_WAIT_POLICY", "passive", 0);
  // The drawing scripts read published results.h5 files, which no run holds open; results of an
  // older cellspread may still be open for writing by a run, and HDF5's file locks would refuse
  // them. The scripts use the rows all series have.
  setenv("HDF5_USE_FILE_LOCKING", "FALSE", 0);

  const char* fidelity_name = options.fidelity == Fidelity::paper       ? "paper"
                              : options.fidelity == Fidelity::converged ? "converged"
                                                                        : "quick";
  std::printf("cellspread figures (%s): data in %s, figures in %s\n", fidelity_name, data.string().c_str(),
              figures.string().c_str());
  int failed = 0;
  if (options.slurm) {
    std::vector<StudySubmission> submissions;
    if (spreading_part) {
      submissions.push_back({"fig7_9", spreading_study, data / "fig7_9", false,
                             spreading_tasks(options, spreading_study, data / "fig7_9"), options.overrides});
    }
    for (const SweepStudy& sweep_study : sweep_studies) {
      submissions.push_back({sweep_study.label, sweep_study.study, sweep_study.folder, sweep_study.keep_failed,
                             sweep_study_tasks(options, sweep_study), study_overrides(options, sweep_study)});
      fs::create_directories(sweep_study.folder, error);
    }
    return submit_figures_to_slurm(options, submissions, fs::absolute(out).lexically_normal(), fidelity_name,
                                   part_name(only));
  }
  if (!options.draw_only) {
    std::vector<RunTask> tasks;
    if (spreading_part) tasks = spreading_tasks(options, spreading_study, data / "fig7_9");
    for (const SweepStudy& sweep_study : sweep_studies) {
      for (RunTask& task : sweep_study_tasks(options, sweep_study)) tasks.push_back(std::move(task));
      fs::create_directories(sweep_study.folder, error);
    }
    int interrupted = 0;
    failed += run_tasks(tasks, options.jobs, interrupted);
    if (interrupted) {
      std::printf("cellspread figures: interrupted; the same command resumes the runs\n");
      return interrupted_exit_code(interrupted);
    }
  }

  const std::string python = options.python;
  const fs::path tools = source / "tools";
  const fs::path spreading_results = data / "fig7_9" / "results.h5";
  // The verification chart's data comes from the 2D droplet program (~2 min, not rerun here):
  // OUT/data's copy if one was made, else the one kept in the source tree.
  fs::path young_data = data / "young_angle_droplet2d.csv";
  if (!fs::is_regular_file(young_data)) young_data = source / "paper" / "data" / "young_angle_droplet2d.csv";
  std::vector<std::vector<std::string>> scripts;
  if (spreading_part) {
    if (fs::is_regular_file(spreading_results)) {
      if (!one_figure || only == FiguresPart::fig7) {
        scripts.push_back({python, (tools / "plot_fig7.py").string(), spreading_results.string(), figures.string()});
      }
      if (!one_figure || only != FiguresPart::fig7) {
        scripts.push_back({python, (tools / "plot_spreading.py").string(), spreading_results.string(), figures.string()});
      }
    } else {
      std::printf("  no %s: Figs. 7-9 not drawn\n", spreading_results.string().c_str());
      ++failed;
    }
  }
  if (stiffness_part) {
    scripts.push_back({python, (tools / "plot_stiffness.py").string(), (data / "fig10_12").string(), figures.string()});
  }
  if (paper_part && !one_figure) {
    scripts.push_back({python, (tools / "plot_young.py").string(), young_data.string(),
                       (figures / "young_angle_error.png").string()});
  }
  // The speed charts and their tables (OUT/data/speed/speed_tables.md, which the report includes);
  // a study with no data yet is left out with a note, not a failure.
  if (speed_part) {
    scripts.push_back({python, (tools / "plot_speed.py").string(), (data / "speed").string(), figures.string(),
                       "--fidelity", fidelity_name});
  }
  // Beyond the paper's charts and tables (OUT/figures/beyond.md, which the report includes);
  // with no runs yet (a --draw-only of the paper's data) the report says so.
  if (beyond_part) {
    if (fs::is_directory(data / "beyond")) {
      scripts.push_back({python, (tools / "plot_beyond.py").string(), (data / "beyond").string(), figures.string()});
      // The TFM panels of the crawling cell that goes furthest.
      const fs::path crawler = data / "beyond" / "crawl3d" / "a050" / "results.h5";
      if (fs::is_regular_file(crawler)) {
        scripts.push_back({python, (tools / "plot_traction.py").string(), crawler.string(),
                           (figures / "beyond_traction").string()});
      }
    } else {
      std::printf("  no %s: the studies beyond the paper not drawn\n", (data / "beyond").string().c_str());
    }
  }
  // The refinement series' tables and charts, where the report reads them (OUT/twin/,
  // OUT/fig12_mesh/): each tool refuses a missing or unfinished run with exit 2 (a failure here).
  if (converged) {
    const fs::path twin_out = out / "twin";
    for (const TwinTable& table : twin_tables()) {
      std::vector<std::string> script = {python, (tools / "plot_twin.py").string(), (out / table.folder).string()};
      for (const std::string& name : table.cases) script.push_back((series_data / table.series / name / "results.h5").string());
      if (!table.three_d.empty()) script.insert(script.end(), {"--three-d", (series_data / table.three_d / "results.h5").string()});
      scripts.push_back(std::move(script));
    }
    scripts.push_back({python, (tools / "plot_twin_stiffness.py").string(), twin_out.string(),
                       (series_data / "fig10_twin" / "k1").string(), (series_data / "fig10_twin" / "k2").string(),
                       (series_data / "fig10_twin" / "k4").string(), "--three-d", (series_data / "fig10_3d").string()});
    scripts.push_back({python, (tools / "plot_order_parameter_mesh.py").string(), (out / "fig12_mesh").string(),
                       (series_data / "fig12_mesh").string()});
  }
  // One figure alone gets no report: the report is of every figure of its part. The converged
  // series refresh the claims and error bars of the (quick) report whose own runs are in OUT.
  const bool report = converged ? fs::is_regular_file(spreading_results) : !one_figure;
  if (converged && !report) {
    std::printf("  no %s: REPORT.md is written by `cellspread figures` (quick), which reads these tables\n",
                spreading_results.string().c_str());
  }
  if (report) {
    scripts.push_back({python, (tools / "make_report.py").string(), "--out-dir", out.string(), "--fidelity",
                       converged ? "quick" : fidelity_name, "--source", source.string(), "--spreading",
                       spreading_results.string()});
  }
  for (const auto& script : scripts) {
    const int code = run_script(script);
    if (code != 0) {
      std::printf("  exit %d\n", code);
      ++failed;
    }
  }
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_time).count();
  std::printf("cellspread figures: %s in %.1f s wall (%d failures); %s %s\n", failed ? "done with failures" : "done",
              seconds, failed, one_figure ? "figures in" : converged ? "tables and charts in" : "report",
              (one_figure ? figures : converged ? out / "twin" : out / "REPORT.md").string().c_str());
  return failed > 0 ? 4 : 0;
}

}  // namespace cellspread
