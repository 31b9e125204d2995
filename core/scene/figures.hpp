#pragma once
// `cellspread figures`: the paper's figures and paper/REPORT.md from one command (issue 7).
// Runs the Fig. 7-9 study and the Fig. 10-12 sweep of the chosen fidelity into OUT/data/ as
// child `cellspread run` processes (the sweep's own machinery: a complete run is skipped, a
// checkpointed one resumed, so a rerun only redraws), then draws OUT/figures/ with the python
// scripts of the source tree (tools/plot_spreading.py, tools/plot_stiffness.py,
// tools/plot_young.py) and writes OUT/REPORT.md (tools/make_report.py).

#include <string>
#include <vector>

namespace cellspread {

/// How much of the paper to compute: the coarse-mesh studies (*_quick.toml, minutes) or the
/// paper's meshes (hours; see the study headers).
enum class Fidelity { quick, paper };

/// "quick" / "paper" -> Fidelity; anything else throws InputError.
Fidelity parse_fidelity(const std::string& name);

struct FiguresOptions {
  std::string executable;               ///< the cellspread program the runs are made with
  Fidelity fidelity = Fidelity::quick;
  std::string output_folder;            ///< empty: <source>/paper
  int jobs = 1;                         ///< runs at once, each on one thread
  std::vector<std::string> overrides;   ///< --set for every run (short smoke runs)
  bool draw_only = false;               ///< skip the runs, draw from what OUT/data holds
  std::string source_folder;            ///< empty: the source tree this program was built from
  std::string python = "/usr/bin/python3";  ///< the interpreter with h5py, numpy, matplotlib
};

/// The study files of one fidelity, relative to the source tree's studies/.
struct FigureStudies {
  std::string spreading;   ///< Figs. 7-9
  std::string stiffness;   ///< Figs. 10-12 (a sweep)
};
FigureStudies figure_studies(Fidelity fidelity);

/// Runs, draws, reports. Returns 0 when everything was drawn, 4 when a run or a script failed
/// (the rest still drawn from what exists), 128 + signal when interrupted.
int make_figures(const FiguresOptions& options);

}  // namespace cellspread
