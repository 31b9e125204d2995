// Verification: the substrate's volumetric part Newmark-corrected, time.implicit_substrate_bulk
// (SvkKernel::prepare_volumetric_operator, solver/implicit_kick.hpp), on the fundamental
// P-wave mode of the paper's nearly incompressible substrate (nu = 0.493) as a bar, quad4 and hex8.
//
// The bar of wave_speed_bar.cpp (fixed-free, on rollers, N = 40 square elements, uniaxial
// strain): its lowest mode has omega_h = (2 c_p / h) sin(pi / (4 N)), c_p = sqrt((lambda + 2 mu) / rho),
// and in uniaxial strain the stiffness splits exactly into the lambda tr(E) part, a fraction
// lambda / (lambda + 2 mu) of it, and the 2 mu E part. Only the first is corrected (theta = 1/2),
// so the discrete frequency solves
//   sin^2(Omega dt / 2) = (omega_h dt / 2)^2 / (1 + theta (omega_l dt)^2),  omega_l^2 = omega_h^2 lambda / (lambda + 2 mu),
// the Newmark form with the correction on its share of the stiffness alone. The run takes a
// fixed step 4x the explicit limit h / c_p, where leapfrog is unstable (the 2 mu E part alone is
// stable there: its limit is h / sqrt(2 mu / rho) = 6 h / c_p at this nu). The measured frequency
// must match that formula, the energy ledger must close, and the explicit scheme at the same step
// must fail, caught by the engine.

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
  const SvkMaterial material = svk_from_young_poisson(220.0e3, 0.493);  // the paper's substrate (Sec. 3.1)
  const double density = 1000.0;
  const double length = 20.0e-6;  // m
  const int cells = 40;
  const double h = length / cells;
  const double c = svk_wave_speed(material, density);
  const double amplitude = 1.0e-6 * length;  // strain ~ 1.6e-6: SVK is linear to ~1e-12 in the frequency
  const int periods = 10;
  const double theta = 0.5;

  verification::Bar<dim> bar = verification::make_bar<dim>(length, cells, material, density);
  IntegratorOptions options;
  options.implicit_viscosity = true;  // the implicit kick's machinery (the substrate has no viscosity)
  options.implicit_substrate_bulk = true;
  options.implicit_bulk_theta = theta;
  options.implicit_tolerance = 1e-9;
  options.fixed_dt = 4.0 * h / c;
  const verification::PeriodMeasurement m = verification::measure_fundamental<dim>(bar, length, amplitude, periods, options);
  const double omega_h = 2.0 * c / h * std::sin(pi / (4.0 * cells));
  const double x = omega_h * m.dt;
  const double lambda_share = material.lambda / (material.lambda + 2.0 * material.mu);
  const double omega_newmark = 2.0 / m.dt * std::asin(0.5 * x / std::sqrt(1.0 + theta * lambda_share * x * x));
  const double omega_leapfrog = 2.0 / m.dt * std::asin(0.5 * x);
  std::printf("%s: dt = %.4g s = %.2f x h / c_p, omega_h dt = %.4f, lambda share %.4f, %lld steps over %d periods\n",
              element_name, m.dt, m.dt * c / h, x, lambda_share, m.steps, m.periods);
  std::printf("%s: omega %.10g rad/s, Newmark on the lambda part %.10g (%+.3e), leapfrog %.10g (%+.3e), "
              "semi-discrete %.10g\n",
              element_name, m.omega, omega_newmark, m.omega / omega_newmark - 1.0, omega_leapfrog,
              m.omega / omega_leapfrog - 1.0, omega_h);
  std::string what(element_name);
  // What separates measurement and formula: CG stops at 1e-9 relative residual; the operator
  // omits the geometric part lambda tr(E) grad N . grad N, of relative size strain ~ 1.6e-6 in
  // the correction theta (omega dt)^2 ~ 1.2e-2 (2e-8 of omega); SVK's own nonlinearity ~ strain^2;
  // the crossings' interpolation as in wave_speed_bar.cpp. 1e-6 leaves room for all of them and is
  // 6000x below leapfrog's difference.
  checks.relative(what + " omega vs Newmark (lambda part, theta = 1/2) omega", m.omega, omega_newmark, 1e-6,
                  "one discrete mode: CG tolerance, the omitted geometric tangent (~2e-8), round-off");
  verification::check_ledger_and_explicit_failure<dim>(
      checks, element_name, [&] { return verification::make_bar<dim>(length, cells, material, density); }, length,
      amplitude, m.steps, options, false, " explicit leapfrog at 4x its P-wave limit fails (1 = caught)",
      "central differences are unstable beyond h / c_p; the engine must catch it, not run on");
}

}  // namespace

int main() {
  omp_set_num_threads(1);  // 40 elements; results do not depend on the thread count
  verification::Checks checks("implicit_substrate_p_wave (the substrate's lambda part Newmark-corrected at 4x h / c_p)");
  run_case<2>(checks, "quad4");
  run_case<3>(checks, "hex8");
  return checks.exit_code();
}
