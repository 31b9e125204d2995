// `cellspread figures`: its command line (bad fidelity, bad -j, help) and the drawing + report
// pipeline on a tiny synthetic results set (tests/helpers/make_synthetic_results.py), with
// --draw-only so that nothing is run: seconds, not the minutes of the real studies.

#include "cli_runner.hpp"
#include "params/study.hpp"
#include "cli/figures.hpp"
#include "util/errors.hpp"

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <map>

namespace {

using cli_test::read_text;
using cli_test::run_cli;
using cli_test::ScratchFolder;

const char* kPython = "/usr/bin/python3";

bool python_can_draw() {
  const std::string probe = std::string(kPython) + " -c 'import h5py, numpy, matplotlib' >/dev/null 2>&1";
  return std::system(probe.c_str()) == 0;
}

TEST(Figures, FidelityNamesParse) {
  EXPECT_EQ(cellspread::parse_fidelity("quick"), cellspread::Fidelity::quick);
  EXPECT_EQ(cellspread::parse_fidelity("paper"), cellspread::Fidelity::paper);
  EXPECT_THROW(cellspread::parse_fidelity("fast"), cellspread::InputError);
  EXPECT_EQ(cellspread::figure_studies(cellspread::Fidelity::quick).stiffness, "fig10_12_stiffness_quick.toml");
  // Paper fidelity runs the Fig. 7-9 scene (E = 220 kPa) under the sweep's IMEX settings; it is
  // not a case of the stiffness sweep (whose II has E = 100 kPa).
  EXPECT_EQ(cellspread::figure_studies(cellspread::Fidelity::paper).spreading, "fig7_9_reference.toml");
  EXPECT_EQ(cellspread::figure_studies(cellspread::Fidelity::quick).spreading, "fig7_9_spreading_quick.toml");
  // The speed charts' studies: four per fidelity, each present in the source tree.
  for (const auto fidelity : {cellspread::Fidelity::quick, cellspread::Fidelity::paper}) {
    const auto speed = cellspread::figure_studies(fidelity).speed;
    EXPECT_EQ(speed.size(), 4u);
    for (const std::string& study : speed) {
      EXPECT_TRUE(std::filesystem::is_regular_file(std::string(CELLSPREAD_SOURCE_DIR) + "/studies/" + study)) << study;
    }
  }
  EXPECT_EQ(cellspread::parse_figures_part("speed"), cellspread::FiguresPart::speed);
  EXPECT_EQ(cellspread::parse_figures_part("fig9"), cellspread::FiguresPart::fig9);
  EXPECT_EQ(cellspread::parse_figures_part("fig12"), cellspread::FiguresPart::fig12);
  EXPECT_EQ(cellspread::parse_figures_part("beyond"), cellspread::FiguresPart::beyond);
  // The studies beyond the paper: each in the source tree, a sweep (the figures run its cases).
  EXPECT_EQ(cellspread::beyond_studies().size(), 4u);
  for (const std::string& study : cellspread::beyond_studies()) {
    const std::string path = std::string(CELLSPREAD_SOURCE_DIR) + "/studies/" + study;
    ASSERT_TRUE(std::filesystem::is_regular_file(path)) << study;
    EXPECT_FALSE(cellspread::load_study(path, {}).sweep.empty()) << study;
  }
  EXPECT_THROW(cellspread::parse_figures_part("fast"), cellspread::InputError);
  EXPECT_THROW(cellspread::parse_figures_part("fig13"), cellspread::InputError);
}

// The converged fidelity's series: every study in the source tree, loadable with the series' own
// overrides, its folder named once; every case a table draws is a case of its series, and the
// twin's series refine by halving (the tables' observed order assumes r = 2).
TEST(Figures, ConvergedSeriesAndTheirTablesAgree) {
  EXPECT_EQ(cellspread::parse_fidelity("converged"), cellspread::Fidelity::converged);
  const std::string studies = std::string(CELLSPREAD_SOURCE_DIR) + "/studies/";
  std::map<std::string, cellspread::Study> series;
  for (const cellspread::ConvergenceStudy& study : cellspread::convergence_studies()) {
    EXPECT_EQ(series.count(study.label), 0u) << study.label << " twice";
    ASSERT_TRUE(std::filesystem::is_regular_file(studies + study.study)) << study.study;
    series.emplace(study.label, cellspread::load_study(studies + study.study, study.overrides));
    EXPECT_FALSE(series.at(study.label).sweep.empty()) << study.study << ": the figures run a sweep's cases";
  }
  const auto has_case = [&](const std::string& label, const std::string& name) {
    if (series.count(label) == 0) return false;
    for (const cellspread::SweepCase& sweep_case : series.at(label).sweep) {
      if (sweep_case.name == name) return true;
    }
    return false;
  };
  for (const cellspread::TwinTable& table : cellspread::twin_tables()) {
    for (const std::string& name : table.cases) EXPECT_TRUE(has_case(table.series, name)) << table.folder << ": " << name;
    if (!table.three_d.empty()) {
      const std::size_t slash = table.three_d.rfind('/');
      EXPECT_TRUE(has_case(table.three_d.substr(0, slash), table.three_d.substr(slash + 1))) << table.three_d;
    }
  }
  for (const char* level : {"k1", "k2", "k4"}) {
    EXPECT_EQ(series.count(std::string("fig10_twin/") + level), 1u) << level;
  }
  EXPECT_EQ(series.at("fig10_twin/k4").parameters.mesh.refinement, 4);
}

TEST(Figures, PaperSpreadingStudyIsTheFig79SceneUnderTheSweepsScheme) {
  const std::string studies = std::string(CELLSPREAD_SOURCE_DIR) + "/studies/";
  const auto paper = cellspread::figure_studies(cellspread::Fidelity::paper);
  const cellspread::Parameters spreading = cellspread::load_study(studies + paper.spreading, {}).parameters;
  const cellspread::Parameters scene = cellspread::load_study(studies + "fig7_9_spreading.toml", {}).parameters;
  const cellspread::Parameters sweep = cellspread::load_study(studies + paper.stiffness, {}).parameters;
  // The scene's physics (Sec. 3.1: E = 220 kPa, eps = 5e-16 J): exact, both read from the same file.
  EXPECT_EQ(spreading.substrate.youngs_modulus, scene.substrate.youngs_modulus);
  EXPECT_EQ(spreading.adhesion.epsilon, scene.adhesion.epsilon);
  EXPECT_EQ(spreading.substrate.youngs_modulus, 2.2e5);
  // The sweep's scheme (implicit viscosity, kappa / 16, director substeps): exact, the same values.
  EXPECT_EQ(spreading.time.scheme, sweep.time.scheme);
  EXPECT_EQ(spreading.cell.bulk_modulus, sweep.cell.bulk_modulus);
  EXPECT_EQ(spreading.nematic.max_substeps, sweep.nematic.max_substeps);
}

TEST(Figures, BadArgumentsExitTwoBeforeAnythingRuns) {
  ScratchFolder scratch("figures-args");
  const auto out = scratch.path() / "out";
  const auto bad_fidelity = run_cli("figures --fidelity fast --out '" + out.string() + "'", scratch.path());
  EXPECT_EQ(bad_fidelity.exit_code, 2) << bad_fidelity.err;
  EXPECT_NE(bad_fidelity.err.find("fidelity"), std::string::npos) << bad_fidelity.err;
  const auto bad_jobs = run_cli("figures -j 0 --out '" + out.string() + "'", scratch.path());
  EXPECT_EQ(bad_jobs.exit_code, 2) << bad_jobs.err;
  const auto bad_part = run_cli("figures --only nothing --out '" + out.string() + "'", scratch.path());
  EXPECT_EQ(bad_part.exit_code, 2) << bad_part.err;
  const auto bad_override = run_cli("figures --set nosuch.key=1 --out '" + out.string() + "'", scratch.path());
  EXPECT_EQ(bad_override.exit_code, 2) << bad_override.err;
  // The converged fidelity is one part: --only is refused before any series starts, and a bad
  // --set is refused by every series' check before the first run.
  const auto converged_part = run_cli("figures --fidelity converged --only fig9 --out '" + out.string() + "'", scratch.path());
  EXPECT_EQ(converged_part.exit_code, 2) << converged_part.err;
  EXPECT_NE(converged_part.err.find("converged"), std::string::npos) << converged_part.err;
  const auto converged_override =
      run_cli("figures --fidelity converged --set nosuch.key=1 --out '" + out.string() + "'", scratch.path());
  EXPECT_EQ(converged_override.exit_code, 2) << converged_override.err;
  EXPECT_FALSE(std::filesystem::exists(out / "data" / "fig7_9" / "results.h5"));
  EXPECT_FALSE(std::filesystem::exists(out / "data" / "convergence" / "twin" / "k1" / "results.h5"));
}

TEST(Figures, HelpNamesTheOptions) {
  ScratchFolder scratch("figures-help");
  const auto help = run_cli("figures --help", scratch.path());
  EXPECT_EQ(help.exit_code, 0);
  for (const char* option : {"--fidelity", "--out", "--jobs", "--draw-only", "--only"}) {
    EXPECT_NE(help.out.find(option), std::string::npos) << option << "\n" << help.out;
  }
}

/// The synthetic results set of tests/helpers/make_synthetic_results.py in `folder`; its exit code.
int write_synthetic_results(const std::filesystem::path& folder) {
  const std::string make = std::string(kPython) + " '" + CELLSPREAD_SOURCE_DIR +
                           "/tests/helpers/make_synthetic_results.py' '" + folder.string() + "'";
  return std::system(make.c_str());
}

TEST(Figures, DrawsAndReportsFromASyntheticResultsSet) {
  if (!python_can_draw()) GTEST_SKIP() << kPython << " has no h5py / matplotlib";
  ScratchFolder scratch("figures-synthetic");
  ASSERT_EQ(write_synthetic_results(scratch.path()), 0);
  const auto result = run_cli("figures --draw-only --out '" + scratch.path().string() + "'", scratch.path());
  ASSERT_EQ(result.exit_code, 0) << result.out << result.err;
  EXPECT_NE(result.out.find("s wall"), std::string::npos) << result.out;
  for (const char* figure : {"fig7_snapshots.png", "fig9a_area.png", "fig9b_loglog.png", "fig8_mcl_rings.png", "fig10_area_stiffness.png",
                             "fig11_final_shapes.png", "fig12_order_parameter.png", "young_angle_error.png"}) {
    EXPECT_TRUE(std::filesystem::is_regular_file(scratch.path() / "figures" / figure)) << figure;
  }
  const std::string report = read_text(scratch.path() / "REPORT.md");
  // The synthetic areas scale with epsilon, so the ordering holds; the exponent is exactly 1 early.
  EXPECT_NE(report.find("A_I < A_II < A_III is **true**"), std::string::npos) << report;
  EXPECT_NE(report.find("1.000 +- 0.000"), std::string::npos) << report;
  EXPECT_NE(report.find("no director"), std::string::npos);
  EXPECT_NE(report.find("| Eq. 1 |"), std::string::npos) << "equation table missing";
  // No speed runs in the synthetic set: the section says so (the charts are not drawn).
  EXPECT_NE(report.find("## Speed: work-precision, stability, scaling"), std::string::npos) << report;
  EXPECT_NE(report.find("no runs of studies/speed/stability"), std::string::npos) << report;
  // Nor runs beyond the paper: its section says how to make them.
  EXPECT_NE(report.find("## Beyond the paper"), std::string::npos) << report;
  EXPECT_NE(report.find("`cellspread figures --only beyond`"), std::string::npos) << report;
}

// One figure alone: its drawing, none of the others, no report.
TEST(Figures, OnlyFig9DrawsFig9Alone) {
  if (!python_can_draw()) GTEST_SKIP() << kPython << " has no h5py / matplotlib";
  ScratchFolder scratch("figures-fig9");
  ASSERT_EQ(write_synthetic_results(scratch.path()), 0);
  const auto result = run_cli("figures --draw-only --only fig9 --out '" + scratch.path().string() + "'", scratch.path());
  ASSERT_EQ(result.exit_code, 0) << result.out << result.err;
  for (const char* figure : {"fig9a_area.png", "fig9b_loglog.png"}) {
    EXPECT_TRUE(std::filesystem::is_regular_file(scratch.path() / "figures" / figure)) << figure;
  }
  for (const char* figure : {"fig7_snapshots.png", "fig10_area_stiffness.png", "young_angle_error.png"}) {
    EXPECT_FALSE(std::filesystem::exists(scratch.path() / "figures" / figure)) << figure;
  }
  EXPECT_FALSE(std::filesystem::exists(scratch.path() / "REPORT.md"));
}

}  // namespace
