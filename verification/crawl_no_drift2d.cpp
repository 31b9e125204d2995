// Verification: a cell with nothing to break its mirror symmetry does not move. Two runs of the
// plane-strain droplet with the contact friction of studies/crawl2d.toml, each 10 us:
//   1. the crawling scene with the actin tension unpolarised (interface.actin_asymmetry = 0):
//      front and rear pull alike, so the net pull 2 a gamma_actin is zero;
//   2. the durotaxis scene (studies/durotaxis2d.toml) with a linear modulus profile of gradient
//      zero and the adhesion following it: the graded code paths (per-element stiffness scales,
//      per-face well depths) with every scale exactly 1.
// The mesh is mirror symmetric about x = 0, so in exact arithmetic the centre of mass stays on
// the axis; round-off breaks the symmetry at the last bit, and a scene that amplified it (an
// instability of the symmetric state, a bias in the new terms) would show as drift.
// Asserted: the largest |x| of the cell's centre of mass over each run below 1e-3 of the cell's
// radius (5 nm), the tolerance for "no drift".

#include "check.hpp"
#include "droplet_case.hpp"

#include "params/study.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

namespace {

struct Drift {
  int exit_code = -1;
  double largest_drift_m = std::nan("");
  double radius_m = 0.0;
  double wall_s = 0.0;
};

/// Runs the embedded study with the overrides and takes the largest |x| of its centre of mass.
Drift run_and_measure(const std::string& study_name, const std::vector<std::string>& overrides, const std::string& tag) {
  const cellspread::Study study = cellspread::load_study("embedded:" + study_name, overrides);
  const verification::CentroidTrack track = verification::run_and_track_centroid(study, tag);
  Drift drift;
  drift.radius_m = study.parameters.cell.radius;
  drift.exit_code = track.exit_code;
  drift.wall_s = track.wall_s;
  if (track.exit_code == 0) {
    double largest = 0.0;
    for (const double x : track.x_m) largest = std::max(largest, std::abs(x));
    drift.largest_drift_m = largest;
  }
  return drift;
}

}  // namespace

int main() {
  verification::Checks checks("no drift of a mirror-symmetric 2D cell (a = 0; a stiffness gradient of zero)");
  const Drift unpolarised =
      run_and_measure("crawl2d.toml", {"interface.actin_asymmetry=0", "time.t_end=1e-5"}, "crawl-a0");
  const Drift flat_gradient = run_and_measure(
      "durotaxis2d.toml", {"substrate.modulus_profile=linear", "substrate.modulus_gradient=0", "time.t_end=1e-5"},
      "durotaxis-g0");
  for (const auto& [name, drift] : {std::pair{"a = 0", unpolarised}, std::pair{"gradient 0", flat_gradient}}) {
    std::printf("  %s: largest |x_c| %.3e m over 10 us (radius %.2e m), wall %.1f s, exit %d\n", name,
                drift.largest_drift_m, drift.radius_m, drift.wall_s, drift.exit_code);
    checks.absolute(std::string(name) + ": the run reaches t_end", drift.exit_code, 0, 0, "exit code of the run");
    checks.absolute(std::string(name) + ": largest |x| of the centre of mass / radius", drift.largest_drift_m / drift.radius_m,
                    0.0, 1e-3, "the issue's bound for no drift; exact symmetry gives round-off (~1e-15)");
  }
  return checks.exit_code();
}
