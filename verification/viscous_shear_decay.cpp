// Verification: viscous decay of a shear mode in the cell fluid, sigma = kappa ln J 1 + 2 mu d
// (Eq. 25, first two terms), quad4 (plane strain) and hex8.
//
// A block 0 <= x <= W, -L/2 <= y <= L/2 (0 <= z <= W in 3D) starts with the velocity
//   v_x = U sin(pi y / L),  v_y = v_z = 0.
// The flow is isochoric (div v = 0, so J stays 1 and the pressure kappa ln J vanishes) and
// d_xy = (U pi / 2L) cos(pi y / L) is its only rate of deformation, so
//   sigma_xy = mu U (pi / L) cos(pi y / L),
// which vanishes on y = +-L/2: the top and bottom are free. On the x-sides sigma . e_x =
// sigma_xy e_y is a y-traction, which rollers in y (v_y = 0 there) supply; the z-sides carry
// no traction at all. The momentum balance rho dv_x/dt = d sigma_xy / dy = -mu k^2 v_x with
// k = pi / L then makes the field an exact eigenmode decaying as exp(-nu k^2 t), nu = mu / rho:
// the velocity amplitude at the rate nu k^2, the kinetic energy at 2 nu k^2.
//
// Fluid: the paper's cell, kappa = 2.2e8 Pa, mu = 1e-2 Pa s, rho = 1000 kg/m^3, unreduced:
// on a 10 um block the acoustic step (h / 469 m/s ~ 1.3 ns) against the decay time
// 1 / (nu k^2) ~ 1 us needs only ~1500 steps. Hourglass control c_hg = 0.1 (the default):
// the mode is linear in every element, so the hourglass forces vanish identically.
//
// Expected discretisation errors. On N elements across y with lumped masses the mode is an
// exact discrete eigenvector, sin(pi y_j / L) at the nodes (one-point integration is exact
// for a velocity linear in y in each element), with the semi-discrete rate
//   nu k_h^2,  k_h = (2 / h) sin(k h / 2)  (relative -(k h)^2 / 12 = -3.2e-3 for N = 16),
// and the explicit step evaluates the viscous force at v^(n-1/2), so each step multiplies the
// mode by (1 - nu k_h^2 dt): measured rate -ln(1 - nu k_h^2 dt) / dt (+ nu k^2 dt / 2 ~ 3e-4).
// The check against nu k^2 within 2 percent is the requirement; the check against this
// discrete rate is the sharper one.

#include "check.hpp"
#include "shear_mode_case.hpp"
#include "solver/leapfrog_integrator.hpp"

#include <omp.h>

#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <numbers>
#include <string>
#include <vector>

namespace {

using namespace cellspread;

constexpr double pi = std::numbers::pi;

/// Least-squares slope of y against t.
double fitted_slope(const std::vector<double>& t, const std::vector<double>& y) {
  const double n = static_cast<double>(t.size());
  double t_mean = 0.0;
  double y_mean = 0.0;
  for (std::size_t i = 0; i < t.size(); ++i) {
    t_mean += t[i] / n;
    y_mean += y[i] / n;
  }
  double covariance = 0.0;
  double variance = 0.0;
  for (std::size_t i = 0; i < t.size(); ++i) {
    covariance += (t[i] - t_mean) * (y[i] - y_mean);
    variance += (t[i] - t_mean) * (t[i] - t_mean);
  }
  return covariance / variance;
}

template <int dim>
void run_case(verification::Checks& checks, const char* element_name) {
  const CellFluid fluid{2.2e8, 1.0e-2};
  const double density = 1000.0;
  const double height = 10.0e-6;  // L, m
  const int cells_across = 16;    // N, along y
  const double h = height / cells_across;
  const double speed = 1.0e-4;    // U, m/s: peak shear strain U L / (pi nu) ~ 3e-5, so the
                                  // mesh hardly distorts during the decay
  const double kinematic_viscosity = fluid.viscosity / density;
  const double wavenumber = pi / height;
  const double rate = kinematic_viscosity * wavenumber * wavenumber;  // nu k^2, 1/s

  verification::ShearBlock<dim> block =
      verification::make_shear_block<dim>(fluid, density, height, cells_across, speed);
  SystemState<dim>& state = block.state;
  ForceTerms<dim>& terms = block.terms;

  IntegratorOptions options;  // automatic dt, 0.5 x the smallest critical step
  LeapfrogIntegrator<dim> integrator(state, terms, options);
  integrator.initialize();
  const double dt0 = state.dt;
  const BodyState<dim>& b = state.bodies[0];

  // Modal amplitude of v_x on the mode shape, mass weighted, and the largest velocity
  // component outside the mode (v_y, v_z, and v_x minus its modal part).
  const std::vector<double>& shape = block.shape;
  const auto amplitude = [&] { return verification::shear_amplitude(block); };
  const auto off_mode = [&](double a) {
    double worst = 0.0;
    for (std::size_t i = 0; i < b.x.size(); ++i) {
      Vec<dim> rest = b.v[i];
      rest[0] -= a * shape[i];
      worst = std::max(worst, rest.cwiseAbs().maxCoeff());
    }
    return worst;
  };

  // Samples over one decay time of the amplitude: v^(n+1/2) lives at t_n + dt_n / 2, the
  // ledger's kinetic form 1/2 v^(n-1/2) . M v^(n+1/2) at t_n.
  std::vector<double> velocity_time;
  std::vector<double> log_amplitude;
  std::vector<double> energy_time;
  std::vector<double> log_kinetic;
  double worst_off_mode = 0.0;
  const auto begin = std::chrono::steady_clock::now();
  while (state.time < 1.0 / rate) {
    integrator.step();
    const double a = amplitude();
    velocity_time.push_back(state.time + 0.5 * state.dt);
    log_amplitude.push_back(std::log(a));
    energy_time.push_back(state.time);
    log_kinetic.push_back(std::log(integrator.energies().kinetic));
    worst_off_mode = std::max(worst_off_mode, off_mode(a) / speed);
  }
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - begin).count();
  const double amplitude_rate = -fitted_slope(velocity_time, log_amplitude);
  const double kinetic_rate = -fitted_slope(energy_time, log_kinetic);

  const double discrete_wavenumber = 2.0 / h * std::sin(0.5 * wavenumber * h);
  const double semi_discrete_rate = kinematic_viscosity * discrete_wavenumber * discrete_wavenumber;
  const double discrete_rate = -std::log(1.0 - semi_discrete_rate * dt0) / dt0;
  const EnergyLedger& ledger = integrator.energies();
  std::printf("%s: N = %d, h = %.4g m, nu k^2 = %.9g 1/s, dt = %.6g s (binding %s), %lld steps to t = %.4g s, %.3f s\n",
              element_name, cells_across, h, rate, dt0, integrator.binding_limit().mechanism.c_str(),
              state.step, state.time, seconds);
  std::printf("%s: predicted rate error: lumped mass %+.3e, explicit viscous step %+.3e\n", element_name,
              semi_discrete_rate / rate - 1.0, discrete_rate / semi_discrete_rate - 1.0);
  std::printf("%s: ledger: kinetic %.6e J, dissipated %.6e J, initial %.6e J, residual %.3e J (%.3e of dissipated)\n",
              element_name, ledger.kinetic, ledger.dissipated, ledger.initial_total, ledger.residual,
              ledger.residual / ledger.dissipated);

  std::string what(element_name);
  checks.relative(what + " amplitude decay rate vs nu k^2", amplitude_rate, rate, 2e-2,
                  "requirement; expected -3.2e-3 (lumped mass) +3.3e-4 (explicit step)");
  what = element_name;
  checks.relative(what + " kinetic energy decay rate vs 2 nu k^2", kinetic_rate, 2.0 * rate, 2e-2,
                  "requirement; the same errors as the amplitude");
  what = element_name;
  // What is left between the two: the x-sides tilt with the accumulated shear
  // gamma <= U L / (pi nu) (3.2e-5), so the rollers in y leave an x-traction gamma sigma_xy
  // unbalanced there. That perturbs the mode at first order in gamma (motion outside the
  // mode, bounded by gamma U below) and its decay rate only at second order, gamma^2 ~ 1e-9;
  // round-off pressure (kappa 1e-15 ~ 2e-7 Pa against mu U k ~ 0.3 Pa) is smaller still.
  const double peak_shear = speed * height / (pi * kinematic_viscosity);
  checks.relative(what + " amplitude rate vs discrete -ln(1 - nu k_h^2 dt)/dt", amplitude_rate, discrete_rate,
                  1e-8, "one discrete eigenmode; the tilting x-sides change the rate at gamma^2 ~ 1e-9");
  what = element_name;
  checks.absolute(what + " max off-mode velocity / U", worst_off_mode, 0.0, peak_shear,
                  "bounded by the peak shear gamma = U L / (pi nu): the x-sides tilt by gamma");
  what = element_name;
  // The ledger integrates the dissipation by a rectangle rule with the rate at v^(n+1/2),
  // while the kick's work uses the mean of v^(n-1/2) and v^(n+1/2): for a mode decaying by
  // (1 - lambda dt) per step this counts lambda dt / 2 too little of each step's loss.
  checks.absolute(what + " |ledger residual| / dissipated", std::fabs(ledger.residual) / ledger.dissipated, 0.0,
                  rate * dt0, "rectangle rule for the dissipated energy: first order, lambda dt / 2 expected");
}

}  // namespace

int main() {
  // A few hundred nodes: a thread team costs more than it saves here, and the kernels' results
  // do not depend on the thread count (fem/element_assembly.hpp), so only the run time changes.
  omp_set_num_threads(1);
  verification::Checks checks("viscous_shear_decay (cell fluid shear mode v_x = U sin(pi y / L), rate nu k^2)");
  run_case<2>(checks, "quad4");
  run_case<3>(checks, "hex8");
  return checks.exit_code();
}
