// Regression references of the runs: the headline numbers of each time-dependent study (at
// reduced length where needed) against reference/run_headlines.txt, so a change that moves a
// result is seen. The runs are bitwise reproducible on one machine (tested for 1 and 2
// threads); the tolerance admits last-bit differences of another libm amplified over the run.
//
// Regenerate after an intended change (and say why in the commit):
//   CELLSPREAD_REGENERATE=1 ./build/release/tests/cellspread_unit_tests --gtest_filter='RunRegression*'

#include "cli_runner.hpp"
#include "io/hdf5.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <sstream>

namespace {

namespace fs = std::filesystem;
using cellspread::io::H5File;

const fs::path kSource = CELLSPREAD_SOURCE_DIR;
const fs::path kReference = kSource / "reference" / "run_headlines.txt";

struct RunCase {
  std::string name;
  std::string study;
  std::string overrides;
  double tolerance;     // relative
  std::string why;      // the tolerance's reason
  std::vector<double> area_instants = {};  // s: also the spreading area at these instants
  bool centroid = false;                   // also the cell's centre of mass at the end (a crawling cell)
};

const std::vector<RunCase>& run_cases() {
  static const std::vector<RunCase> cases = {
      {"shear_drop2d", "demo_shear_drop2d.toml", "", 1e-9, "smooth linear decay: last-bit differences stay last-bit"},
      {"substrate_release2d", "demo_substrate_release2d.toml", "", 1e-9, "undamped linear-elastic ringing"},
      {"substrate_release3d", "demo_substrate_release3d.toml", "--set time.t_end=2e-7", 1e-9,
       "undamped linear-elastic ringing, 680 steps"},
      {"droplet2d", "droplet2d.toml", "", 1e-6,
       "contact-band switching and 65,000 steps amplify last-bit differences"},
      {"fig7_9_spreading_quick", "fig7_9_spreading_quick.toml",
       "--set time.t_end=2.4e-6 --set interface.actin_on_time=1.6e-6", 1e-6,
       "3D contact-band switching and rezones over 8,000 steps amplify last-bit differences",
       {0.8e-6, 1.6e-6, 2.4e-6}},
      // The fast settings (IMEX with the implicit bulk and the extrapolated start, weak
      // compressibility / 128, the substrate's lambda part Newmark-corrected, CG
      // tolerance 6e-3, no director, far-field adhesion) on the quick meshes: the scene-level
      // path of each shortcut. At safety 0.35: on these meshes the
      // implicit bulk's steps invert a contact-line element at 0.5 (2.1 us) and 0.25 (6.2 us)
      // (studies/speed/wp_spreading3d_quick.toml, n4_fast_ib). Series rows every 400 steps, as the
      // reference numbers were taken (the study writes one every 20; the rows change nothing else).
      {"fig7_9_fast_quick_mesh", "fig7_9_fast.toml",
       "--set mesh.cell_core_cells=4 --set mesh.cell_shell_layers=2 --set mesh.substrate_core_cells=8 "
       "--set mesh.substrate_ring_layers=5 --set mesh.substrate_layers=2 --set time.t_end=2.4e-6 "
       "--set interface.actin_on_time=1.6e-6 --set time.safety=0.35 --set output.series_every_steps=400",
       1e-6, "3D contact-band switching and conjugate-gradient stops amplify last-bit differences",
       {0.8e-6, 1.6e-6, 2.4e-6}},
      // All physics with the director's diffusion backward Euler, on the quick meshes: the
      // scene-level path of nematic.implicit_diffusion. The cell's bulk explicit here: on these
      // meshes the implicit bulk's steps invert a contact-line element about 0.35 us after the
      // actin tension switches on, at safety 0.4, 0.3 and 0.2 alike, with the director substepped
      // or off as well; the paper meshes run (the study's header). Series rows every 400 steps
      // (the study writes one every 20 for the paper's fits): the areas are read at the rows the
      // reference numbers were taken at.
      {"fig7_9_paper_quick_mesh", "fig7_9_paper.toml",
       "--set mesh.cell_core_cells=4 --set mesh.cell_shell_layers=2 --set mesh.substrate_core_cells=8 "
       "--set mesh.substrate_ring_layers=5 --set mesh.substrate_layers=2 --set time.t_end=2.4e-6 "
       "--set interface.actin_on_time=1.6e-6 --set time.scheme=imex_substrate_bulk --set output.series_every_steps=400",
       1e-6, "3D contact-band switching and conjugate-gradient stops amplify last-bit differences",
       {0.8e-6, 1.6e-6, 2.4e-6}},
      // The axisymmetric twin at the paper's counts to 0.8 t0 (0.5 s): the (r, z) fluid, substrate,
      // tensions and ring-ring adhesion under the fast scheme, with the rezone.
      {"fig7_9_twin", "fig7_9_twin.toml", "", 1e-6,
       "contact-band switching, rezones and conjugate-gradient stops amplify last-bit differences",
       {3.2e-6, 8.0e-6, 16.0e-6}},
      // The twin with every ingredient to 0.8 t0 (1 s): the director's implicit diffusion with the
      // rotation inside the solve, at the substrate's step.
      {"fig7_9_twin_director", "fig7_9_twin_director.toml", "", 1e-6,
       "contact-band switching, rezones and conjugate-gradient stops amplify last-bit differences",
       {3.2e-6, 8.0e-6, 16.0e-6}},
      // Fig. 10 on the twin, its case II to 0.4 t0 (0.4 s): the neo-Hookean substrate's implicit
      // lambda part under fast with the director, the study's one setting for all seven cases.
      {"fig10_12_twin_II", "fig10_12_twin.toml", "--case II --set time.t_end=8e-6", 1e-6,
       "contact-band switching, rezones and conjugate-gradient stops amplify last-bit differences",
       {2.0e-6, 4.0e-6, 8.0e-6}},
      // The crawling droplet's a = 0.5 case to 5 us (3 s): the polarised actin tension with its
      // frame following the footprint, and the contact friction.
      {"crawl2d_a050", "crawl2d.toml", "--case a050 --set time.t_end=5e-6", 1e-6,
       "contact-band switching and rezones over 30,000 steps amplify last-bit differences",
       {}, true},
      // The droplet on a stiffness gradient with the adhesion following it, to 5 us (2 s): the
      // graded substrate kernel and adhesion strengths with the contact friction.
      {"durotaxis2d_both", "durotaxis2d.toml", "--case both --set time.t_end=5e-6", 1e-6,
       "contact-band switching and rezones over 30,000 steps amplify last-bit differences",
       {}, true},
      // The 3D cell crawling on the paper meshes under the fast scheme, 3 us after its polarised
      // actin tension switched on (12 s): the tension's frame following the footprint, the contact
      // friction and the contact patch's in-plane rezone in 3D.
      {"crawl3d_a050", "crawl3d.toml", "--case a050 --set time.t_end=1.1e-5", 1e-6,
       "3D contact-band switching, rezones and conjugate-gradient stops amplify last-bit differences",
       {}, true},
      // The weakly pulled 3D cell of crawl3d_linear.toml on a reduced mesh (n = 4/2, substrate
      // 8/5/2) to 1 us after the switch (3 s): the adhesion's quadrature of order 5 in 3D (25
      // points a face) on the stiff substrate.
      {"crawl3d_linear_a020", "crawl3d_linear.toml",
       "--case a020 --set time.t_end=9e-6 --set mesh.cell_core_cells=4 --set mesh.cell_shell_layers=2 "
       "--set mesh.substrate_core_cells=8 --set mesh.substrate_ring_layers=5 --set mesh.substrate_layers=2",
       1e-6, "3D contact-band switching, rezones and conjugate-gradient stops amplify last-bit differences", {}, true},
      // The 3D cell on the stiffness gradient with eps following it, to 11 us (12 s): the graded
      // hex8 substrate kernel and per-face well depths under the fast scheme.
      {"durotaxis3d_both", "durotaxis3d.toml", "--case both --set time.t_end=1.1e-5", 1e-6,
       "3D contact-band switching, rezones and conjugate-gradient stops amplify last-bit differences",
       {}, true},
  };
  return cases;
}

std::vector<std::pair<std::string, double>> headline_numbers(const fs::path& results,
                                                             const std::vector<double>& area_instants,
                                                             bool centroid) {
  const H5File file = H5File::open_read_only(results);
  const auto last = [&](const std::string& series) { return file.read_dataset<double>("/series/" + series).data.back(); };
  std::vector<std::pair<std::string, double>> numbers = {{"time_s", last("time")}, {"steps", last("step")}};
  // Energies that are round-off against the run's energy scale (the dissipation of a cell at
  // rest, the compression energy of a divergence-free flow) carry no result: left out.
  const std::pair<std::string, double> energies[] = {{"energy_kinetic_J", last("energy_kinetic_J")},
                                                     {"energy_stored_J", last("energy_stored_J")},
                                                     {"energy_dissipated_J", last("energy_dissipated_J")}};
  double scale = 0.0;
  for (const auto& [name, value] : energies) scale += std::fabs(value);
  for (const auto& energy : energies) {
    if (std::fabs(energy.second) > 1e-6 * scale) numbers.push_back(energy);
  }
  const double radius = last("contact_radius_m");
  if (radius > 0.0) {
    numbers.emplace_back("contact_radius_m", radius);
    numbers.emplace_back("contact_angle_deg", last("contact_angle_deg"));
  }
  // The spreading area at the last series row at or before each instant (rows every
  // series_every_steps; the row times are themselves part of the bitwise trajectory).
  const std::vector<double> time = file.read_dataset<double>("/series/time").data;
  const std::vector<double> area = file.read_dataset<double>("/series/spreading_area_m2").data;
  for (const double instant : area_instants) {
    std::size_t row = 0;
    while (row + 1 < time.size() && time[row + 1] <= instant * (1.0 + 1e-12)) ++row;
    char name[64];
    std::snprintf(name, sizeof name, "spreading_area_m2_at_%.3gs", instant);
    numbers.emplace_back(name, area[row]);
  }
  if (centroid) {
    const std::vector<double> track = file.read_dataset<double>("/series/cell_centroid_m").data;
    numbers.emplace_back("cell_centroid_x_m", track[track.size() - file.dataset_dims("/series/cell_centroid_m")[1]]);
  }
  return numbers;
}

TEST(RunRegression, HeadlineNumbersOfEveryRunMatchReference) {
  const cli_test::ScratchFolder scratch("run-regression");
  std::map<std::string, std::vector<std::pair<std::string, double>>> measured;
  for (const RunCase& run : run_cases()) {
    const fs::path out = scratch.path() / run.name;
    const auto result = cli_test::run_cli("run -q '" + (kSource / "studies" / run.study).string() + "' " + run.overrides +
                                              " --out '" + out.string() + "'",
                                          scratch.path());
    ASSERT_EQ(result.exit_code, 0) << run.name << ": " << result.err;
    measured[run.name] = headline_numbers(out / "results.h5", run.area_instants, run.centroid);
  }

  if (std::getenv("CELLSPREAD_REGENERATE")) {
    std::ofstream out(kReference);
    out << "# Headline numbers of the runs (tests/test_run_regression.cpp, which holds each case's\n"
           "# study, overrides, relative tolerance and its reason).\n"
           "# Regenerate: CELLSPREAD_REGENERATE=1 ./build/release/tests/cellspread_unit_tests "
           "--gtest_filter='RunRegression*'\n"
           "# case quantity value\n";
    out.precision(15);
    for (const auto& [name, numbers] : measured) {
      for (const auto& [quantity, value] : numbers) out << name << " " << quantity << " " << value << "\n";
    }
    GTEST_SKIP() << "regenerated " << kReference;
  }

  std::map<std::string, double> reference;
  std::ifstream in(kReference);
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream fields(line);
    std::string name, quantity;
    double value = 0.0;
    if (fields >> name >> quantity >> value) reference[name + " " + quantity] = value;
  }
  ASSERT_FALSE(reference.empty()) << "no reference at " << kReference;
  for (const RunCase& run : run_cases()) {
    for (const auto& [quantity, value] : measured[run.name]) {
      const auto found = reference.find(run.name + " " + quantity);
      if (found == reference.end()) {
        ADD_FAILURE() << run.name << " " << quantity << " = " << value << " has no reference (regenerate)";
        continue;
      }
      const double scale = std::max(std::fabs(found->second), 1e-300);
      EXPECT_LE(std::fabs(value - found->second) / scale, run.tolerance)
          << run.name << " " << quantity << ": " << value << " against " << found->second << " (" << run.why << ")";
    }
  }
}

}  // namespace
