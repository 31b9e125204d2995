#pragma once
// `cellspread figures`: the paper's figures and paper/REPORT.md from one command.
// Runs the Fig. 7-9 study and the Fig. 10-12 sweep of the chosen fidelity into OUT/data/ as
// child `cellspread run` processes (the sweep's own machinery: a complete run is skipped, a
// checkpointed one resumed, so a rerun only redraws), then draws OUT/figures/ with the python
// scripts of the source tree (tools/plot_spreading.py, tools/plot_stiffness.py,
// tools/plot_young.py) and writes OUT/REPORT.md (tools/make_report.py).
// Also the speed charts' sweep studies (studies/speed/: work-precision of the 2D
// droplet and the 3D spreading, the stability map, the scaling) into OUT/data/speed/<study>/,
// drawn by tools/plot_speed.py into OUT/figures/speed_*.png and tables the report includes.
// Their failed cases are results (kept, not rerun). --only speed / paper runs one part, --only fig9
// one figure (the Figs. 7-9 run and its drawing; fig10 ... fig12 the stiffness sweep and its).
// --fidelity converged runs the refinement series instead (convergence_studies()) and draws
// their tables and charts beside the report (OUT/twin/, OUT/fig12_mesh/).
// With a SLURM scheduler the runs are submitted instead (one job array per study, each task one
// run, as `run --scheduler slurm` submits a sweep), then the drawing as a job that starts once
// every one of them ended well (afterok) and is cancelled when one fails: `figures --draw-only`.

#include "cli/sweep.hpp"

#include <optional>
#include <string>
#include <vector>

namespace cellspread {

/// How much of the paper to compute: the coarse-mesh studies (*_quick.toml, minutes), the
/// paper's meshes (hours; see the study headers), or the refinement series behind the error bars
/// (converged: convergence_studies(), 37 min at -j 2 on two cores).
enum class Fidelity { quick, paper, converged };

/// "quick" / "paper" / "converged" -> Fidelity; anything else throws InputError.
Fidelity parse_fidelity(const std::string& name);

/// Which part of the figures to make: everything, the paper's figures (Figs. 7-12), the speed
/// charts, the studies beyond the paper (beyond_studies()), or one figure of the paper (its runs
/// and its drawing alone, no report).
enum class FiguresPart { all, paper, speed, beyond, fig7, fig8, fig9, fig10, fig11, fig12 };

/// "all" / "paper" / "speed" / "beyond" / "fig7" ... "fig12" -> FiguresPart; anything else throws InputError.
FiguresPart parse_figures_part(const std::string& name);

struct FiguresOptions {
  std::string executable;               ///< the cellspread program the runs are made with
  Fidelity fidelity = Fidelity::quick;
  std::string output_folder;            ///< empty: <source>/paper
  int jobs = 1;                         ///< runs at once, each on one thread
  std::vector<std::string> overrides;   ///< --set for every run (short smoke runs)
  bool draw_only = false;               ///< skip the runs, draw from what OUT/data holds
  FiguresPart only = FiguresPart::all;  ///< --only: one part of the figures
  std::string source_folder;            ///< empty: the source tree this program was built from
  std::string python = "/usr/bin/python3";  ///< the interpreter with h5py, numpy, matplotlib
  std::optional<SlurmOptions> slurm;    ///< --scheduler slurm: submit the runs and the drawing
};

/// The study files of one fidelity, relative to the source tree's studies/.
struct FigureStudies {
  std::string spreading;   ///< Figs. 7-9 (its own run: E = 220 kPa, not a case of the stiffness sweep)
  std::string stiffness;   ///< Figs. 10-12 (a sweep)
  std::vector<std::string> speed;  ///< the speed charts' sweeps (studies/speed/)
};
FigureStudies figure_studies(Fidelity fidelity);

/// The studies beyond the paper (crawling, durotaxis), run case by case into OUT/data/beyond/<stem>/
/// at every fidelity but converged (they are short) and drawn by tools/plot_beyond.py into
/// OUT/figures/beyond_*.png and OUT/figures/beyond.md, which the report includes.
std::vector<std::string> beyond_studies();

/// One refinement series of the converged fidelity: a sweep study run case by case into
/// OUT/data/convergence/<label>/, with `overrides` (the series' own --set, e.g. the twin's mesh
/// refinement) before the command line's and each case's.
struct ConvergenceStudy {
  std::string label;                   ///< the folder under OUT/data/convergence/
  std::string study;                   ///< relative to the source tree's studies/
  std::vector<std::string> overrides;
};
/// The converged fidelity's series, longest cases first (the -j slots fill in this order): Fig. 12
/// on n = 10, 14, 18; the seven substrates in 3D and on the twin at k = 4, 2, 1; the Figs. 7-9
/// twin (k = 1 ... 8, the director series, the cell and the substrate refined apart) and the 3D
/// scene beside it. Their tables (tools/plot_twin.py, plot_twin_stiffness.py,
/// plot_order_parameter_mesh.py) go to OUT/twin/ and OUT/fig12_mesh/, which the report embeds.
std::vector<ConvergenceStudy> convergence_studies();

/// One table of tools/plot_twin.py the converged fidelity draws: into OUT/<folder>, from the
/// cases of the series `series` (coarsest first), beside the 3D run `three_d` ("series/case",
/// empty for none).
struct TwinTable {
  std::string folder;
  std::string series;
  std::vector<std::string> cases;
  std::string three_d;
};
std::vector<TwinTable> twin_tables();

/// Runs, draws, reports. Returns 0 when everything was drawn, 4 when a run or a script failed
/// (the rest still drawn from what exists), 128 + signal when interrupted.
int make_figures(const FiguresOptions& options);

}  // namespace cellspread
