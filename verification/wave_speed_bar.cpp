// Verification: the longitudinal (P-) wave speed of the St. Venant-Kirchhoff substrate,
// c_p = sqrt((lambda + 2 mu) / rho), in a one-dimensional bar, quad4 (plane strain) and hex8.
//
// The bar: 0 <= X <= L along x, one element of side h = L / N across, every node on rollers
// (all transverse components fixed) and the end X = 0 fully fixed, the end X = L free. Every
// cross-section then moves as one, the strain is uniaxial (E_yy = E_zz = 0), so the axial
// stiffness is lambda + 2 mu in plane strain and in 3D alike, and the continuum problem is
// the fixed-free wave equation with fundamental mode
//   u(X, t) = A sin(pi X / (2 L)) cos(omega_1 t),   omega_1 = pi c_p / (2 L).
//
// How c is measured: from the PERIOD of the fundamental mode, started from its mode shape at a
// small amplitude with zero velocity, c = 2 L omega_1 / pi = 4 L / T. Not from a pulse
// arrival: a pulse on the lumped-mass mesh disperses (short wavelengths travel slower), so its
// arrival time depends on the threshold used to detect it, while a single mode has one sharp
// frequency. Moreover, sin(pi X / (2 L)) sampled at the nodes X_i = i h is exactly the lowest
// eigenvector of the lumped-mass chain (nodal masses rho A h, rho A h / 2 at the free end,
// springs (lambda + 2 mu) A / h), so the run is one discrete mode and its period is known in
// closed form:
//   semi-discrete   omega_h   = (2 c_p / h) sin(pi / (4 N))          (lumped mass: too low),
//   leapfrog        sin(omega_dt dt / 2) = omega_h dt / 2             (central difference: too high).
// The check against c_p within 1 percent is the requirement; the check against omega_dt is the
// sharper one, that the code does exactly what this analysis says.
//
// Material: the paper's substrate, E = 220 kPa, nu = 0.493, rho = 1000 kg/m^3 (c_p = 73 m/s).
// Time step: the integrator's automatic choice, 0.5 x the term's critical step h / c_p.

#include "bar_case.hpp"
#include "check.hpp"

#include <omp.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <string>
#include <vector>

namespace {

using namespace cellspread;

constexpr double pi = std::numbers::pi;

template <int dim>
void run_case(verification::Checks& checks, const char* element_name) {
  const SvkMaterial material = svk_from_young_poisson(220.0e3, 0.493);
  const double density = 1000.0;
  const double length = 1.0e-3;  // m: a 1 mm bar; the result is scale free (c_p = 4 L / T)
  const int cells = 40;
  const double h = length / cells;
  const double wave_speed = svk_wave_speed(material, density);
  // Tip amplitude 1e-6 L (strain ~ 1.6e-6): the SVK frequency shift, of order strain^2, is
  // ~1e-12 relative, far below what is measured; the displacement still keeps ~10 digits
  // against the positions' round-off (1e-16 L).
  const double amplitude = 1.0e-6 * length;
  const int periods = 10;

  verification::Bar<dim> bar = verification::make_bar<dim>(length, cells, material, density);
  const IntegratorOptions options;  // automatic dt: safety 0.5 x the critical step
  const auto begin = std::chrono::steady_clock::now();
  const verification::PeriodMeasurement m = verification::measure_fundamental<dim>(bar, length, amplitude, periods, options);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - begin).count();

  const double measured_speed = 2.0 * length * m.omega / pi;
  const double courant = m.dt * wave_speed / h;
  const double omega_semi_discrete = 2.0 * wave_speed / h * std::sin(pi / (4.0 * cells));
  const double omega_leapfrog = 2.0 / m.dt * std::asin(omega_semi_discrete * m.dt / 2.0);
  std::printf("%s: N = %d, h = %.4g m, c_p = %.9g m/s, dt = %.6g s (Courant %.4f), %lld steps over %d periods, %.3f s\n",
              element_name, cells, h, wave_speed, m.dt, courant, m.steps, m.periods, seconds);

  const double lumped_error = omega_semi_discrete / (pi * wave_speed / (2.0 * length)) - 1.0;
  const double leapfrog_error = omega_leapfrog / omega_semi_discrete - 1.0;
  std::printf("%s: predicted c error: lumped mass %+.3e, central difference %+.3e, together %+.3e\n", element_name,
              lumped_error, leapfrog_error, (1.0 + lumped_error) * (1.0 + leapfrog_error) - 1.0);

  std::string what(element_name);
  checks.relative(what + " critical step / (h / c_p) at t = 0", m.dt / options.safety, h / wave_speed, 1e-12,
                  "square elements: characteristic length is h exactly (round-off only)");
  what = element_name;
  char reason[160];
  std::snprintf(reason, sizeof reason, "requirement; the discretisation error expected is %.1e, (Courant^2 - 1) pi^2 / (96 N^2)",
                (courant * courant - 1.0) * pi * pi / (96.0 * cells * cells));
  checks.relative(what + " wave speed 4 L / T vs c_p", measured_speed, wave_speed, 1e-2, reason);
  what = element_name;
  // What separates the two: the cubic crossing interpolation, O((omega dt)^5) ~ 1e-14; the
  // SVK nonlinearity, a shift of order strain^2 ~ 3e-12; the automatic step re-chosen from
  // the deformed mesh, varying by ~strain and changing the leapfrog error by
  // ~strain (omega dt)^2 / 24 ~ 3e-11; round-off 1e-16 L / 1e-6 L = 1e-10 per sample,
  // averaged over the crossings.
  checks.relative(what + " omega vs discrete leapfrog omega_dt", m.omega, omega_leapfrog, 1e-9,
                  "one discrete mode: interpolation, SVK, step variation, round-off < 1e-10");
}

}  // namespace

int main() {
  // Bars of 40 elements: a thread team costs more than it saves, and the kernels' results do
  // not depend on the thread count (fem/element_assembly.hpp).
  omp_set_num_threads(1);
  verification::Checks checks("wave_speed_bar (c_p = sqrt((lambda + 2 mu) / rho), fixed-free bar on rollers)");
  run_case<2>(checks, "quad4");
  run_case<3>(checks, "hex8");
  return checks.exit_code();
}
