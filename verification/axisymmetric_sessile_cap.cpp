// Verification: the equilibrium contact angle of an axisymmetric sessile drop (studies/
// droplet2d.toml as the meridional half-plane revolved about r = 0: a sphere of r = 5 um
// settling on a disc; axisymmetric_case.hpp) for theta = 45, 60, 90, 120 and 135 deg asked, on
// a refinement series of the cell mesh (core 6, 8, 12, 16; shell = core / 2), and the modified
// angle (Eq. 2), each against the model's exact equilibrium (sessile_profile.hpp).
//
// What the reference is, and why it is not Young's angle. The study derives gamma_ms from the
// requested angle with the adhesion's work w counted,
//   cos theta_Y = (gamma_ms - gamma_cs + w) / gamma_cm,
// with gamma_cs = gamma_cm and w = 0.1 gamma_cm (gamma_ms = gamma_cm (0.9 + cos theta) stays
// positive up to 154 deg). That is the balance at a straight contact line, and plane strain
// meets it (young_angle_droplet2d: 90.00 deg). A drop of revolution has a curved line, and the
// contact band the model's adhesion and contact weight spread over ~sigma0 then carries a line
// energy: the model's own equilibrium, the augmented Young-Laplace equation of sessile_profile.hpp
// solved to 1e-10, reads +2.11, +0.08, -2.31, -3.67, -3.98 deg off theta_Y at the paper's
// sigma0 / r = 0.2 (sigma0 = 1 um on a 5 um cell), the shift falling as 1 / a on larger drops
// (90 deg: -0.50, -0.26, -0.13, -0.067 deg at r = 40, 80, 160, 320 um). So three things are
// asserted:
// 1. The twin meets the model: its cap within 0.5 deg of the exact equilibrium's on the finest
//    mesh (the requirement), the error shrinking with h (observed order between the two finest
//    meshes positive where the error exceeds the fit's 0.05 deg scatter), the cap settled.
// 2. The model meets Young in the limit of a straight line: the exact equilibrium on drops of
//    r = 80, 160, 320 um, extrapolated in 1 / a (Richardson with the 1 / a and 1 / a^2 terms),
//    within 1e-3 deg of theta_Y (what is left is the O(sigma0^3 / a^3) remainder: 2e-5 to 6e-5
//    deg measured, against shifts of 0.03 to 0.5 deg on those drops).
// 3. The same for the modified angle: theta = 90 deg with gamma_actin = 0.5 gamma_cm from t = 0,
//    cos theta' = (gamma_ms + gamma_actin - gamma_cs + w) / gamma_cm = 0.5, theta' = 60 deg.
// 4. The paper's calibrated tensions, gamma_cs = 0.0135 N/m (60 deg asked): the cell's own
//    tension falls from gamma_cm to gamma_cs across the band, the exact equilibrium's cap is
//    55.51 deg (4.49 deg below the asked angle at the film plane: the scenes' "plateau angle
//    below the effective one" is the model's, not an error), and the band folds the free
//    surface through vertical below g_half. Asserted: the cap within 0.5 deg, and the area
//    between the nodes within 1 % of the disc the exact crossing of g_half encloses (measured
//    +0.02 deg and 0.12 % on core 16).
//
// Both drops are read alike: the sphere with its centre on the axis fitted to the meridian
// above 2 sigma0 over the film (fit_cap_on_axis), the exact profile at the FE nodes' heights.
// Measured on core 16: the twin's cap lies 0.080 to 0.111 deg above the exact one at the five
// angles and the modified one, with observed orders 1.6 to 3.1 between core 12 and 16.
// The run's own contact_angle_deg (the series' fit; mean over the last 1 us) is printed beside
// and not asserted: it measures from the contact line's foot (observe/contact_line.cpp), the
// fully-in-contact nodes next to the band, whose gap lies anywhere between the film's 0.59 sigma0
// and the band's 0.8 sigma0; on finer meshes the foot node sits nearer the band's edge, so that
// angle drifts down with h (90 deg: -0.68 deg off the exact cap on core 16, +0.70 on core 6).
//
// Settling and cost: the drop overshoots while spreading (90 deg: 84.3 deg at 3.9 us) and its
// cap at 12 us is within 0.07, 0.001 and 0.03 deg of its 20 us value at 45, 60 and 90 deg
// (core 12; t_end = 12 us there); at 120 and 135 deg, on a smaller contact disc, it rings with a
// period of ~6 us, so t_end = 20 us there. imex_bulk (axisymmetric_case.hpp): 3720 to 6199 steps
// a run, 0.4 s (core 6) to 4 s (core 16, 45 deg) on one core (printed); the exact profiles take
// milliseconds each.

#include "axisymmetric_case.hpp"
#include "check.hpp"
#include "sessile_profile.hpp"

#include <omp.h>

#include <cmath>
#include <cstdio>
#include <numbers>
#include <string>
#include <vector>

namespace {

using verification::AxisymmetricDropletResult;
using verification::DropletMesh;

constexpr double kDegree = std::numbers::pi / 180.0;

/// t_end, s: settled (see the header); the drops of 120 and 135 deg, on a smaller contact disc,
/// ring longer.
double end_time(double requested_deg) { return requested_deg > 100.0 ? 20e-6 : 12e-6; }

std::string angle_override(double degrees) {
  char text[64];
  std::snprintf(text, sizeof text, "interface.theta_young_deg=%.17g", degrees);
  return text;
}

/// The model's exact equilibrium for the FE run: its parameters, its final volume, read at its
/// fit's heights.
struct ExactCap {
  verification::SessileProfile profile;
  verification::CapFit cap;
};

ExactCap exact_cap_of(const AxisymmetricDropletResult& run, bool actin) {
  const cellspread::Parameters& p = run.parameters;
  ExactCap exact;
  exact.profile = verification::solve_sessile_profile(p.interface.gamma_cm, verification::binding_potential(p, actin),
                                                      run.volume_m3, run.series.expected_deg * kDegree);
  exact.cap = verification::cap_of_profile(exact.profile, run.cap.heights_m);
  return exact;
}

/// The exact equilibrium's cap angle for a drop of radius `radius_m` (the same parameters),
/// read on 400 heights evenly spaced from 2 sigma0 to the top; and its contact radius a (where
/// the contact weight is 1/2).
struct LargeDrop {
  double angle_deg;
  double contact_radius_m;
};

LargeDrop large_drop(const cellspread::Parameters& p, bool actin, double radius_m, double initial_deg) {
  const double volume = 4.0 / 3.0 * std::numbers::pi * radius_m * radius_m * radius_m;
  const verification::SessileProfile profile = verification::solve_sessile_profile(
      p.interface.gamma_cm, verification::binding_potential(p, actin), volume, initial_deg * kDegree);
  const double sigma0 = p.adhesion.sigma0;
  const double height = profile.top_height_m - profile.film_height_m;
  std::vector<double> heights;
  for (int i = 1; i < 400; ++i) heights.push_back(2.0 * sigma0 + (height - 2.0 * sigma0) * i / 400.0);
  const double half_weight = cellspread::half_contact_weight_gap(p.interface.contact_gap_sigma0 * sigma0,
                                                                 p.interface.contact_transition_sigma0 * sigma0);
  return {verification::cap_of_profile(profile, heights).angle_deg,
          verification::profile_radius_at(profile, half_weight)};
}

/// Richardson in 1 / a through three drops: theta = theta_inf + c1 / a + c2 / a^2.
double straight_line_limit(const std::vector<LargeDrop>& drops) {
  const double x0 = 1.0 / drops[0].contact_radius_m, x1 = 1.0 / drops[1].contact_radius_m,
               x2 = 1.0 / drops[2].contact_radius_m;
  const double y0 = drops[0].angle_deg, y1 = drops[1].angle_deg, y2 = drops[2].angle_deg;
  // Lagrange interpolation through (x_i, y_i), evaluated at x = 0.
  return y0 * (x1 * x2) / ((x0 - x1) * (x0 - x2)) + y1 * (x0 * x2) / ((x1 - x0) * (x1 - x2)) +
         y2 * (x0 * x1) / ((x2 - x0) * (x2 - x1));
}

void print_run(const char* label, const DropletMesh& mesh, const AxisymmetricDropletResult& run, double exact_deg) {
  const verification::DropletResult& r = run.series;
  std::printf("  %s  core %2d shell %d  h_min %.3e m  cap on axis %8.3f (vs exact %+7.3f, vs Young %+7.3f, drift "
              "%+.3f, %2d points, pole %+.1e m)  run's angle %8.3f (vs exact %+7.3f)  a %.3f um  min J %.3f"
              "  %lld steps  %.1f s  exit %d\n",
              label, mesh.core_cells, mesh.shell_layers, r.smallest_element_m, run.cap.angle_deg,
              run.cap.angle_deg - exact_deg, run.cap.angle_deg - r.expected_deg, run.cap_drift_deg, run.cap.points,
              run.cap.pole_offset_m, r.measured_deg, r.measured_deg - exact_deg,
              std::sqrt(r.contact_width_m / std::numbers::pi) * 1e6, r.min_scaled_jacobian, run.steps, r.wall_s,
              r.exit_code);
  std::fflush(stdout);
}

/// Asserts the straight-line limit of the model for the run's parameters (item 2 of the header).
void check_straight_line_limit(verification::Checks& checks, const std::string& what,
                               const AxisymmetricDropletResult& run, bool actin) {
  std::vector<LargeDrop> drops;
  for (const double radius : {80e-6, 160e-6, 320e-6}) {
    drops.push_back(large_drop(run.parameters, actin, radius, run.series.expected_deg));
    std::printf("  %s  exact equilibrium, r = %3.0f um: a = %6.1f um, cap %8.4f deg (vs Young %+.4f)\n", what.c_str(),
                radius * 1e6, drops.back().contact_radius_m * 1e6, drops.back().angle_deg,
                drops.back().angle_deg - run.series.expected_deg);
  }
  checks.absolute(what + ", exact equilibrium as a -> infinity", straight_line_limit(drops), run.series.expected_deg,
                  1e-3, "deg: Richardson in 1 / a leaves O(sigma0^3 / a^3), 6e-5 deg measured; the shifts are 0.03-0.5 deg");
}

}  // namespace

int main() {
  omp_set_num_threads(1);  // the axisymmetric terms are serial; a spinning team only costs time
  verification::Checks checks("axisymmetric_sessile_cap (a drop of revolution against its exact equilibrium)");
  const std::vector<DropletMesh> meshes = {{6, 3}, {8, 4}, {12, 6}, {16, 8}};
  double total_wall = 0.0;
  for (const double requested : {45.0, 60.0, 90.0, 120.0, 135.0}) {
    std::vector<double> errors;
    AxisymmetricDropletResult finest;
    ExactCap exact;
    const std::vector<std::string> base = verification::axisymmetric_young_overrides(end_time(requested));
    for (const DropletMesh& mesh : meshes) {
      std::vector<std::string> overrides = verification::with_mesh(base, mesh);
      overrides.push_back(angle_override(requested));
      finest = verification::run_axisymmetric_droplet(overrides);
      exact = exact_cap_of(finest, /*actin=*/false);
      char label[32];
      std::snprintf(label, sizeof label, "theta %5.1f", requested);
      print_run(label, mesh, finest, exact.cap.angle_deg);
      total_wall += finest.series.wall_s;
      errors.push_back(finest.cap.angle_deg - exact.cap.angle_deg);
    }
    std::printf("  theta %5.1f  exact equilibrium: cap %.4f deg (vs Young %+.4f), film %.4e m, xi %.3e m, p %.5e Pa\n",
                requested, exact.cap.angle_deg, exact.cap.angle_deg - finest.series.expected_deg,
                exact.profile.film_height_m, exact.profile.healing_length_m, exact.profile.pressure_Pa);
    const std::string what = "theta = " + std::to_string(static_cast<int>(requested)) + " deg";
    for (std::size_t i = 1; i < errors.size(); ++i) {
      const bool same_sign = errors[i] * errors[i - 1] > 0.0;
      const double order = std::log(std::fabs(errors[i - 1] / errors[i])) /
                           std::log(static_cast<double>(meshes[i].core_cells) / meshes[i - 1].core_cells);
      std::printf("  theta %5.1f  cap vs exact: observed order between core %d and %d: %s%.2f\n", requested,
                  meshes[i - 1].core_cells, meshes[i].core_cells, same_sign ? "" : "(errors change sign) ", order);
      if (i + 1 == errors.size() && std::fabs(errors[i]) > 0.05) {
        checks.at_least(what + ", cap vs exact, observed order (core 12 to 16)", same_sign ? order : -INFINITY, 0.0,
                        "the error must shrink with h where it is above the fit's 0.05 deg scatter");
      }
    }
    checks.absolute(what + ", cap on axis vs exact, finest mesh (core 16)", finest.cap.angle_deg, exact.cap.angle_deg,
                    0.5, "deg, the requirement");
    checks.absolute(what + ", cap on axis settled (drift over the last 2 us)", finest.cap_drift_deg, 0.0, 0.1,
                    "deg: small against the 0.5 deg asked");
    check_straight_line_limit(checks, what, finest, /*actin=*/false);
  }

  // The modified angle: gamma_actin = 0.5 gamma_cm from t = 0 at theta = 90 deg: theta' = 60 deg.
  std::vector<std::string> overrides =
      verification::with_mesh(verification::axisymmetric_young_overrides(end_time(60.0)), meshes.back());
  overrides.push_back(angle_override(90.0));
  overrides.push_back("interface.gamma_actin=0.0364");
  overrides.push_back("interface.actin_on_time=0");
  const AxisymmetricDropletResult modified = verification::run_axisymmetric_droplet(overrides, /*late_stage=*/true);
  const ExactCap exact = exact_cap_of(modified, /*actin=*/true);
  print_run("theta' 60.0", meshes.back(), modified, exact.cap.angle_deg);
  total_wall += modified.series.wall_s;
  checks.absolute("the modified-angle run reaches t_end", modified.series.exit_code, 0, 0, "exit code of the run");
  checks.absolute("theta' (Eq. 2), cap on axis vs exact (core 16)", modified.cap.angle_deg, exact.cap.angle_deg, 0.5,
                  "deg, the requirement");
  check_straight_line_limit(checks, "theta' (Eq. 2)", modified, /*actin=*/true);

  // The paper's calibrated tensions: gamma_cs = 0.0135 N/m against gamma_cm = 0.0728, theta = 60
  // deg asked. The cell's own tension then falls from gamma_cm to gamma_cs across the band (G(z)
  // in sessile_profile.hpp), and the equilibrium's cap sits about 4.5 deg below the asked angle
  // at the film plane; the band folds the free surface through vertical below g_half, so the area
  // between the nodes is checked too: the disc the crossing at g_half encloses, against the exact
  // profile's radius there.
  std::vector<std::string> calibrated =
      verification::with_mesh(verification::axisymmetric_young_overrides(end_time(60.0)), meshes.back());
  calibrated.push_back(angle_override(60.0));
  calibrated.push_back("interface.gamma_cs=0.0135");
  const AxisymmetricDropletResult paper_tensions = verification::run_axisymmetric_droplet(calibrated);
  const ExactCap exact_paper = exact_cap_of(paper_tensions, /*actin=*/false);
  print_run("gamma_cs 0.0135", meshes.back(), paper_tensions, exact_paper.cap.angle_deg);
  total_wall += paper_tensions.series.wall_s;
  const double sigma0 = paper_tensions.parameters.adhesion.sigma0;
  const double half_weight = cellspread::half_contact_weight_gap(
      paper_tensions.parameters.interface.contact_gap_sigma0 * sigma0,
      paper_tensions.parameters.interface.contact_transition_sigma0 * sigma0);
  const double exact_line = verification::profile_radius_at(exact_paper.profile, half_weight);
  double widest = 0.0;  // the exact meridian's largest radius below g_half: the fold's outer edge
  for (std::size_t i = 0; i < exact_paper.profile.r.size() && exact_paper.profile.z[i] <= half_weight; ++i) {
    widest = std::max(widest, exact_paper.profile.r[i]);
  }
  std::printf("  gamma_cs 0.0135  exact equilibrium: cap %.4f deg (vs asked %+.4f), line at g_half r = %.4f um, the fold "
              "out to %.4f um; twin area between the nodes %.5e m^2 (disc r = %.4f um)\n",
              exact_paper.cap.angle_deg, exact_paper.cap.angle_deg - paper_tensions.series.expected_deg,
              exact_line * 1e6, widest * 1e6, paper_tensions.area_between_nodes_m2,
              std::sqrt(paper_tensions.area_between_nodes_m2 / std::numbers::pi) * 1e6);
  checks.absolute("gamma_cs = 0.0135 N/m, cap on axis vs exact (core 16)", paper_tensions.cap.angle_deg,
                  exact_paper.cap.angle_deg, 0.5, "deg, the requirement");
  checks.relative("gamma_cs = 0.0135 N/m, area between the nodes vs the exact line's disc (core 16)",
                  paper_tensions.area_between_nodes_m2, std::numbers::pi * exact_line * exact_line, 0.01,
                  "the area a 0.5 deg cap error moves on this drop (about 1 %); the fold counted twice was +10 %");
  std::printf("total run time %.1f s\n", total_wall);
  return checks.exit_code();
}
