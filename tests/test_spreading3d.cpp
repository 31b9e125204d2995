// The 3D spreading scene of Figs. 7-9 at CI size: studies/fig7_9_spreading_quick.toml (cell 256
// hex8, substrate 448 hex8, all physics: tensions, adhesion, actin, the director with substeps)
// with the late stage brought forward, run through the CLI as a user would. Checks what the
// full scene must show: the contact area grows (from the contact band's initial weight), the gap
// under the cell's centre settles near the flat-gap equilibrium g*, the area grows again once
// the actin tension is on, the energy balance holds, no element inverts. The director's own
// outputs are tested in tests/test_nematic.cpp and tests/test_checkpoint.cpp.

#include "cli_runner.hpp"
#include "io/hdf5.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

namespace {

namespace fs = std::filesystem;
using cellspread::io::H5File;

const fs::path kSource = CELLSPREAD_SOURCE_DIR;

constexpr double kActinOn = 2.4e-6;  // s: the late stage from 0.12 t0 (the paper's 0.40 t0 is too long for CI)
constexpr double kEnd = 3.6e-6;      // s
constexpr double kSigma0 = 1.0e-6;   // m, the preset's
const double kFlatGap = std::pow(15.0, -1.0 / 6.0) * kSigma0;  // g* = 0.637 um (Eq. 9-11 on flat faces)

struct Snapshot {
  double time;
  std::vector<double> cell;       // N x 3
  std::vector<double> substrate;  // M x 3
};

/// Cell bottom minus substrate top within 1 um of the axis: the lowest cell node and the
/// highest substrate node there (both bodies are axisymmetric about x = y = 0).
double centre_gap(const Snapshot& s) {
  constexpr double kAxisRadius = 1.0e-6;
  double cell_bottom = INFINITY, substrate_top = -INFINITY;
  for (std::size_t i = 0; i + 2 < s.cell.size(); i += 3) {
    if (std::hypot(s.cell[i], s.cell[i + 1]) < kAxisRadius) cell_bottom = std::min(cell_bottom, s.cell[i + 2]);
  }
  for (std::size_t i = 0; i + 2 < s.substrate.size(); i += 3) {
    if (std::hypot(s.substrate[i], s.substrate[i + 1]) < kAxisRadius) {
      substrate_top = std::max(substrate_top, s.substrate[i + 2]);
    }
  }
  return cell_bottom - substrate_top;
}

/// Shortest text that reads back as the same double (std::to_string prints %f: 2.4e-6 -> "0.000002").
std::string exact(double value) {
  char text[32];
  std::snprintf(text, sizeof text, "%.17g", value);
  return text;
}

/// Runs the reduced scene to kEnd into scratch/name; `actin` false: the passive stage throughout.
fs::path run_reduced_scene(const cli_test::ScratchFolder& scratch, const std::string& name, bool actin) {
  const fs::path out = scratch.path() / name;
  const auto result = cli_test::run_cli(
      "run -q '" + (kSource / "studies" / "fig7_9_spreading_quick.toml").string() +
          "' --set interface.actin_on_time=" + exact(kActinOn) +
          (actin ? "" : " --set interface.gamma_actin=0") + " --set time.t_end=" + exact(kEnd) +
          " --set 'output.snapshot_times=[" + exact(kActinOn) + "]' --set output.snapshot_interval=1e-3"
          " --set output.series_every_steps=50 --out '" + out.string() + "'",
      scratch.path());
  EXPECT_EQ(result.exit_code, 0) << name << ": " << result.err;
  return out;
}

double final_area(const fs::path& run) {
  return H5File::open_read_only(run / "results.h5").read_dataset<double>("/series/spreading_area_m2").data.back();
}

TEST(Spreading3d, ReducedSceneAdheresSettlesAtTheFlatGapAndSpreadsAgainUnderActin) {
  const cli_test::ScratchFolder scratch("spreading3d");
  const fs::path out = run_reduced_scene(scratch, "actin", true);
  const fs::path passive = run_reduced_scene(scratch, "passive", false);
  ASSERT_FALSE(HasFailure());

  const H5File file = H5File::open_read_only(out / "results.h5");
  const auto series = [&](const std::string& name) { return file.read_dataset<double>("/series/" + name).data; };
  const std::vector<double> time = series("time");
  const std::vector<double> area = series("spreading_area_m2");
  const std::vector<double> jacobian = series("min_scaled_jacobian");
  const std::vector<double> residual = series("energy_residual_J");
  const std::vector<double> stored = series("energy_stored_J");
  const std::vector<double> dissipated = series("energy_dissipated_J");
  ASSERT_EQ(area.size(), time.size());
  const auto area_at = [&](double t) {
    const auto it = std::lower_bound(time.begin(), time.end(), t - 1e-12);
    return area[std::min<std::size_t>(it - time.begin(), area.size() - 1)];
  };
  const double a0 = M_PI * 5.0e-6 * 5.0e-6;  // the paper's area unit, 78.54 um^2

  // Adhesion: the cell starts 1 um above the substrate, outside the contact gap (0.8 sigma0) but
  // inside the tension term's smooth contact band (0.8 to 2.3 sigma0), whose partial weights
  // give the series a small initial area (measured 0.26 A0); it must grow several-fold.
  EXPECT_LT(area.front(), 0.3 * a0);
  // Passive spreading: past half of A0 and 4x the initial band by 2 us (measured 2.0 A0; the spherical cap of the
  // 60 degree effective angle has 2.59 A0).
  EXPECT_GT(area_at(2.0e-6), std::max(0.5 * a0, 4.0 * area.front()));

  // Gap under the centre at the actin switch-on: g* minus the Laplace-pressure compression
  // p / k = 2.9e4 Pa / 6.2e11 Pa/m = 47 nm, the rest is the discretisation of the surface
  // integral on faces wider than sigma0 (3 x 3 points per face) and the substrate's indentation
  // under the centre. Tolerance 0.15 sigma0 = 150 nm: three times the Laplace compression.
  Snapshot at_actin{};
  for (const std::string& name : file.children("/snapshots")) {
    const std::string group = "/snapshots/" + name;
    const double t = file.read_attribute<double>(group, "time");
    if (std::fabs(t - kActinOn) < 1e-12) {
      at_actin = {t, file.read_dataset<double>(group + "/cell/coordinates").data,
                  file.read_dataset<double>(group + "/substrate/coordinates").data};
    }
  }
  ASSERT_FALSE(at_actin.cell.empty()) << "no snapshot at the actin switch-on";
  const double gap = centre_gap(at_actin);
  EXPECT_NEAR(gap, kFlatGap, 0.15 * kSigma0) << "centre gap " << gap << " m against g* = " << kFlatGap << " m";

  // Late stage: the actin tension adds gamma_actin to the outward pull at the contact line
  // (Eq. 3): the area gained after kActinOn exceeds that of the same run kept passive. The
  // passive stage still rings here (the area overshoots and recedes, inertial time 1.3 us),
  // so the comparison is with the passive run, not with the area's own earlier slope. Margin:
  // 0.05 A0, the run-to-run difference before the switch is zero (same steps bit for bit).
  const double passive_area = final_area(passive);
  const double actin_area = area.back();
  std::printf("spreading3d: A(%g s) = %.4f A0 with actin, %.4f A0 passive; A(%g s) = %.4f A0; centre gap %.4g m "
              "(g* = %.4g m)\n", kEnd, actin_area / a0, passive_area / a0, kActinOn, area_at(kActinOn) / a0, gap,
              kFlatGap);
  EXPECT_GT(actin_area - passive_area, 0.05 * a0);

  // Energy balance: the residual stays a small fraction of the energy the run moves (stored
  // energy change or dissipation). Measured 3e-3 of it: the contact band of the tension term
  // switches faces in and out of contact, which the trapezoidal ledger does not balance
  // exactly; 1e-2 flags a step that goes unstable, which grows it by orders of magnitude.
  double scale = 0.0, worst_residual = 0.0;
  for (std::size_t i = 0; i < time.size(); ++i) {
    scale = std::max({scale, std::fabs(stored[i] - stored.front()), std::fabs(dissipated[i])});
    worst_residual = std::max(worst_residual, std::fabs(residual[i]));
  }
  EXPECT_LT(worst_residual, 1e-2 * scale) << "residual " << worst_residual << " J, scale " << scale << " J";

  // No inverted element, and the rezone keeps the mesh usable.
  EXPECT_GT(*std::min_element(jacobian.begin(), jacobian.end()), 0.05);
}

}  // namespace
