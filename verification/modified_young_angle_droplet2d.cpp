// Verification: the modified Young angle (Eq. 2-3) on the 2D droplet. The actin tension
// gamma_actin at the moving contact line adds to the substrate's side of the balance,
//   cos theta' = (gamma_ms + gamma_actin - gamma_cs + w) / gamma_cm,
// so a droplet resting at theta spreads to theta' once gamma_actin switches on
// (interface.actin_on_time, core/interfaces/tension_term.hpp).
//
// The case: the Young settings of droplet_case.hpp at theta = 90 deg (gamma_ms derived from
// it), gamma_actin = 0.5 gamma_cm = 0.0364 N/m, so cos theta' = 0.5 and theta' = 60 deg. The
// passive stage runs 8 us (the 90 deg droplet has settled to 0.03 deg by then in
// young_angle_droplet2d), the actin tension switches on, and the run goes on to 28 us, 20 us
// after the switch: the droplet spreads, overshoots and creeps back as in the 60 deg Young case.
// Mesh: disk core 12, shell 6 (the finest of the Young series).
// Asserted: the angle at 28 us (mean over the last 1 us) within 2 deg of theta' (the issue's
// tolerance, as for Young's angle).

#include "check.hpp"
#include "droplet_case.hpp"

#include <cstdio>
#include <string>
#include <vector>

int main() {
  verification::Checks checks("modified Young angle of the 2D droplet (gamma_actin on at 8 us)");
  std::vector<std::string> overrides =
      verification::with_mesh(verification::young_overrides(), verification::DropletMesh{12, 6});
  overrides.push_back("interface.theta_young_deg=90");
  overrides.push_back("interface.gamma_actin=0.0364");
  overrides.push_back("interface.actin_on_time=8e-6");
  overrides.push_back("time.t_end=28e-6");
  const verification::DropletResult result = verification::run_droplet(overrides, /*late_stage=*/true);
  std::printf("  theta' expected %.3f deg, measured %.3f deg, drift over the last 2 us %+.3f deg, contact width %.3f um,"
              " min scaled Jacobian %.3f, wall %.1f s, exit %d\n",
              result.expected_deg, result.measured_deg, result.drift_deg, result.contact_width_m * 1e6,
              result.min_scaled_jacobian, result.wall_s, result.exit_code);
  checks.absolute("the run reaches t_end", result.exit_code, 0, 0, "exit code of the run");
  checks.absolute("theta' (Eq. 2, adhesion work counted)", result.measured_deg, result.expected_deg, 2.0,
                  "deg, the issue's tolerance for the modified Young law on a sigma0-wide interface");
  return checks.exit_code();
}
