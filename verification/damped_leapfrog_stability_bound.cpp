// Verification: the stability bound of the IMEX leapfrog with the viscosity implicit
// (solver/implicit_kick.hpp), damped_leapfrog_critical_step of solver/system.hpp, on the
// top acoustic mode of a viscous fluid bar, quad4 and hex8. It is the bound the damped
// capillary limit (time.damped_capillary_limit, interfaces/tension_term.hpp) rests on.
//
// The bar of stability_threshold.cpp (fixed-free, on rollers, N = 40 square elements) of cell
// fluid: in uniaxial strain the 1-point volumetric term kappa ln J and the viscosity 2 mu d give
// each element the same axial operator, stiffness kappa A / h and damping 2 mu A / h, and the
// hourglass control sees none of it (an axial field linear in X is orthogonal to every
// hourglass vector). So C = (2 mu / kappa) K: every mode of the lumped chain is damped at
// gamma_j = (2 mu / kappa) omega_j^2, and the top one, omega_max = (2 c / h) cos(pi / (4 N)),
// c = sqrt(kappa / rho), with eigenvector (-1)^i sin(pi X / (2 L)) (i the node column), binds:
//   dt_crit = (gamma + sqrt(gamma^2 + 4 omega^2)) / omega^2 at omega = omega_max,
// 1.40x leapfrog's 2 / omega_max for the paper's mu = 0.01 Pa s and kappa = 220 MPa / 16.
// Seeded with that eigenvector, the bulk explicit and the viscosity backward Euler, the mode's
// amplitude is multiplied per step by the dominant root of
//   (1 + gamma dt) z^2 - (2 + gamma dt - (omega dt)^2) z + 1 = 0
// (the other root, about -1 / (1 + gamma dt), dies out within a few steps). At 0.98 dt_crit
// the measured factor per step must be that root (|z| < 1: stable), at 1.02 dt_crit too
// (|z| > 1: unstable), both past leapfrog's own limit.

#include "bar_case.hpp"
#include "check.hpp"

#include <omp.h>

#include <cmath>
#include <cstdio>
#include <limits>
#include <numbers>
#include <string>

namespace {

using namespace cellspread;

constexpr double pi = std::numbers::pi;
constexpr double kLength = 20.0e-6;  // m
constexpr int kCells = 40;
constexpr double kDensity = 1000.0;  // kg/m^3

/// The dominant (most negative) root z of (1 + g) z^2 - (2 + g - W^2) z + 1 = 0, g = gamma dt,
/// W = omega dt: the top mode's factor per step. Real near the bound (discriminant g^2 there).
double dominant_root(double omega, double gamma, double dt) {
  const double g = gamma * dt;
  const double b = 2.0 + g - omega * omega * dt * dt;
  const double discriminant = b * b - 4.0 * (1.0 + g);
  return (b - std::sqrt(discriminant)) / (2.0 * (1.0 + g));
}

/// The top eigenvector (-1)^i sin(pi X / (2 L)) at reference position X (i the node column).
template <int dim>
double top_mode_shape(const Vec<dim>& X) {
  const double h = kLength / kCells;
  return (std::lround(X[0] / h) % 2 == 0 ? 1.0 : -1.0) * std::sin(pi * X[0] / (2.0 * kLength));
}

template <int dim>
double top_mode_amplitude(const BodyState<dim>& body) {
  return verification::modal_amplitude<dim>(body, top_mode_shape<dim>);
}

/// Runs the seeded bar at the fixed step dt and returns the measured factor per step over
/// steps [settle, settle + measured]: the sign of z (alternating) times its magnitude.
template <int dim>
double measured_factor(const CellFluid& fluid, double dt, int settle, int measured, bool detect_failure = false) {
  verification::Bar<dim> bar = verification::make_fluid_bar<dim>(kLength, kCells, fluid, kDensity);
  BodyState<dim>& body = bar.state.bodies[0];
  const double h = kLength / kCells;
  // Strain ~2e-7 at the start (1.7e-5 after 40 steps at 1.02 dt_crit): small enough for kappa ln J
  // and the operator's geometry to stay linear, large enough for the positions' round-off
  // (ulp(X) / amplitude ~ 3e-8) not to blur the amplitude.
  const double amplitude = 1.0e-7 * h;
  for (std::size_t i = 0; i < body.x.size(); ++i) {
    body.x[i][0] = body.reference.nodes[i][0] + amplitude * top_mode_shape<dim>(body.reference.nodes[i]);
  }
  IntegratorOptions options;
  options.implicit_viscosity = true;
  options.implicit_tolerance = 1e-13;  // the kick solved to round-off: z is then the scheme's, not the solver's
  options.fixed_dt = dt;
  options.allow_unstable = true;
  if (!detect_failure) {  // measure the growth itself; the engine's detectors are checked apart
    options.energy_growth_bound = std::numeric_limits<double>::infinity();
    options.kinetic_blowup_factor = std::numeric_limits<double>::infinity();
  }
  LeapfrogIntegrator<dim> integrator(bar.state, bar.terms, options);
  integrator.initialize();
  for (int n = 0; n < settle; ++n) integrator.step();
  const double first = top_mode_amplitude<dim>(body);
  integrator.step();
  const double sign = (top_mode_amplitude<dim>(body) > 0.0) == (first > 0.0) ? 1.0 : -1.0;
  for (int n = 1; n < measured; ++n) integrator.step();
  const double last = top_mode_amplitude<dim>(body);
  return sign * std::pow(std::fabs(last / first), 1.0 / measured);
}

template <int dim>
void run_case(verification::Checks& checks, const char* element_name) {
  const CellFluid fluid{1.375e7, 0.01};  // Pa, Pa s: the IMEX studies' bulk (220 MPa / 16) and the paper's viscosity
  const double h = kLength / kCells;
  const double c = std::sqrt(fluid.bulk_modulus / kDensity);
  const double omega = 2.0 * c / h * std::cos(pi / (4.0 * kCells));
  const double gamma = 2.0 * fluid.viscosity / fluid.bulk_modulus * omega * omega;
  const double critical = damped_leapfrog_critical_step(omega, gamma);
  std::printf("%s: omega_max = %.6e rad/s, gamma = %.6e 1/s (gamma / omega = %.4f), dt_crit = %.6e s = %.4f x 2 / omega\n",
              element_name, omega, gamma, gamma / omega, critical, critical * omega / 2.0);
  for (const double fraction : {0.98, 1.02}) {
    const double dt = fraction * critical;
    // 20 steps let the second root (|z| = 1 / (1 + gamma dt) ~ 0.35) fall to 1e-9 of the first.
    const double z = measured_factor<dim>(fluid, dt, 20, 20);
    const double expected = dominant_root(omega, gamma, dt);
    std::printf("%s: dt = %.2f dt_crit: factor per step %.12f, root %.12f (%s)\n", element_name, fraction, z, expected,
                std::fabs(z) < 1.0 ? "stable" : "unstable");
    std::string what = element_name;
    char label[64];
    std::snprintf(label, sizeof label, " factor per step at %.2f dt_crit", fraction);
    // What separates measurement and root: the positions' round-off on the decaying run (its
    // amplitude falls to 0.005 of the start: ulp(X) / amplitude ~ 6e-6 over 20 steps, 3e-7 per
    // step; measured 2.7e-7 quad4, 1e-7 hex8); the nonlinearity of kappa ln J and of the viscous
    // operator's geometry at strains up to 1.7e-5 on the growing run (measured 1e-10: it enters
    // the mean over the window as the strain squared); the second root's 1e-9 leftover; CG to
    // 1e-13. 2e-6 leaves room and is 2e-5 of the distance to |z| = 1 (~0.12).
    checks.absolute(what + label, z, expected, 2e-6, "linear chain, C = (2 mu / kappa) K: round-off of a decaying amplitude");
  }
  // With the engine's detectors on, the unstable step is caught (not silent) and the stable
  // one runs through the same steps.
  for (const double fraction : {0.98, 1.02}) {
    std::string message = "ran through";
    double caught = 0.0;
    try {
      measured_factor<dim>(fluid, fraction * critical, 20, 200, true);
    } catch (const SimulationFailure& failure) {
      caught = 1.0;
      message = failure.what();
    }
    std::printf("%s: %.2f dt_crit with failure detection: %s\n", element_name, fraction, message.c_str());
    std::string what = element_name;
    checks.absolute(what + (fraction < 1.0 ? " 0.98 dt_crit runs through (0 = yes)" : " 1.02 dt_crit caught (1 = yes)"),
                    caught, fraction < 1.0 ? 0.0 : 1.0, 0.0,
                    "a stable run must not be stopped; an unstable one must be caught, never silent");
  }
}

}  // namespace

int main() {
  omp_set_num_threads(1);  // 40 elements; results do not depend on the thread count
  verification::Checks checks("damped_leapfrog_stability_bound (IMEX leapfrog, implicit viscosity, explicit bulk)");
  run_case<2>(checks, "quad4");
  run_case<3>(checks, "hex8");
  return checks.exit_code();
}
