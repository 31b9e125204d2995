// Verification: the Newmark-corrected bulk of the cell fluid, time.implicit_bulk
// (solver/implicit_kick.hpp), on the fundamental acoustic mode of a fluid bar, quad4 and hex8.
//
// The bar of wave_speed_bar.cpp (fixed-free, on rollers, N = 40 square elements), of cell fluid
// with mu = 0: in uniaxial strain the 1-point volumetric term kappa ln J is a chain of springs
// kappa A / h between the lumped masses, so sin(pi X / (2 L)) at the nodes is its lowest
// eigenvector with omega_h = (2 c / h) sin(pi / (4 N)), c = sqrt(kappa / rho).
//
// The run takes a fixed step 4x the explicit limit h / c, where leapfrog is unstable. The
// implicit kick with the bulk's tangent K (weight theta dt, theta = 1/2) is Newmark's
// beta = theta, gamma = 1/2 scheme, whose discrete frequency solves
//   sin^2(Omega dt / 2) = (omega_h dt / 2)^2 / (1 + theta (omega_h dt)^2),
// 0.6 % below leapfrog's sin(Omega dt / 2) = omega_h dt / 2 at this step: the measured period
// must match the Newmark formula, not leapfrog's. The energy ledger books the correction's
// work with the implicit kick's, so its residual stays at the solver's tolerance; and the
// explicit scheme at the same step must fail, caught by the engine.

#include "bar_case.hpp"
#include "check.hpp"

#include <omp.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <string>

namespace {

using namespace cellspread;

constexpr double pi = std::numbers::pi;

template <int dim>
void run_case(verification::Checks& checks, const char* element_name) {
  const CellFluid fluid{1.375e7, 0.0};  // Pa (the paper's 220 MPa / 16), no viscosity
  const double density = 1000.0;
  const double length = 20.0e-6;  // m
  const int cells = 40;
  const double h = length / cells;
  const double c = std::sqrt(fluid.bulk_modulus / density);
  const double amplitude = 1.0e-6 * length;  // strain ~ 1.6e-6: kappa ln J is linear to ~1e-12
  const int periods = 10;
  const double theta = 0.5;

  verification::Bar<dim> bar = verification::make_fluid_bar<dim>(length, cells, fluid, density);
  IntegratorOptions options;
  options.implicit_viscosity = true;
  options.implicit_bulk = true;
  options.implicit_bulk_theta = theta;
  options.fixed_dt = 4.0 * h / c;
  const verification::PeriodMeasurement m = verification::measure_fundamental<dim>(bar, length, amplitude, periods, options);
  const double omega_h = 2.0 * c / h * std::sin(pi / (4.0 * cells));
  const double x = omega_h * m.dt;
  const double omega_newmark = 2.0 / m.dt * std::asin(0.5 * x / std::sqrt(1.0 + theta * x * x));
  const double omega_leapfrog = 2.0 / m.dt * std::asin(0.5 * x);
  std::printf("%s: dt = %.4g s = %.2f x h / c, omega_h dt = %.4f, %lld steps over %d periods\n", element_name, m.dt,
              m.dt * c / h, x, m.steps, m.periods);
  std::printf("%s: omega %.10g rad/s, Newmark %.10g (%+.3e), leapfrog %.10g (%+.3e), semi-discrete %.10g\n",
              element_name, m.omega, omega_newmark, m.omega / omega_newmark - 1.0, omega_leapfrog,
              m.omega / omega_leapfrog - 1.0, omega_h);
  std::string what(element_name);
  // What separates measurement and formula: CG stops at 1e-9 relative residual; the tangent
  // omits the geometric part kappa ln J dB, of relative size strain ~ 1.6e-6 in the correction
  // theta (omega dt)^2 ~ 1.2e-2 (2e-8 of omega); kappa ln J's own nonlinearity ~ strain^2;
  // the crossings' cubic interpolation errs by the same offset at every crossing (the slope is
  // blind to it). 1e-6 leaves room for all of them and is 6000x below leapfrog's difference.
  checks.relative(what + " omega vs Newmark beta = 1/2 omega", m.omega, omega_newmark, 1e-6,
                  "one discrete mode: CG tolerance, the omitted geometric tangent (~2e-8), round-off");
  verification::check_ledger_and_explicit_failure<dim>(
      checks, element_name, [&] { return verification::make_fluid_bar<dim>(length, cells, fluid, density); }, length,
      amplitude, m.steps, options, true, " explicit leapfrog at 4x its acoustic limit fails (1 = caught)",
      "central differences are unstable beyond h / c; the engine must catch it, not run on");
}

}  // namespace

int main() {
  omp_set_num_threads(1);  // 40 elements; results do not depend on the thread count
  verification::Checks checks("implicit_bulk_acoustic_mode (Newmark-corrected bulk at 4x the acoustic limit)");
  run_case<2>(checks, "quad4");
  run_case<3>(checks, "hex8");
  return checks.exit_code();
}
