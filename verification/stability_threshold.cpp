// Verification: the explicit stability threshold. At 0.9 x the critical step the substrate
// term reports the run stays bounded for 1e5 steps; at 1.1 x it is caught as unstable (a
// SimulationFailure from step()) within 50 steps. quad4 (plane strain) and hex8.
//
// The case must be one whose reported step equals the true one: the fixed-free bar on rollers
// of wave_speed_bar.cpp (square elements, one across, every transverse component held, X = 0
// fixed). Its axial lumped-mass chain has the eigenfrequencies
//   omega_j = (2 c_p / h) sin((2 j - 1) pi / (4 N)),   j = 1 .. N,
// so omega_max = (2 c_p / h) cos(pi / (4 N)) and the true critical step 2 / omega_max exceeds
// the reported h / c_p by only 1 / cos(pi / (4 N)) (3e-4 for N = 40). The program first
// verifies that relation on the ASSEMBLED operator: the stiffness K of the free components by
// central differences of the term's internal forces, the lumped masses M from the term, and
// every eigenvalue of M^-1/2 K M^-1/2 (dense, symmetric), so that modes outside the 1D chain
// (u_x varying across the width) are included too.
//
// The high modes are seeded by a small alternating initial velocity v_x = V (-1)^i (i the node
// column), V = 1e-6 c_p (strain ~1e-6), at zero displacement, the same for both steps.
// Leapfrog multiplies a mode per step by a root of z^2 - (2 - Omega^2) z + 1 = 0,
// Omega = omega dt:
//   0.9: |z| = 1 for every mode (Omega <= 1.8 < 2): bounded. Each mode then conserves its
//        share of the ledger total E, and its stored energy stays below E_j / (1 - (Omega/2)^2),
//        so the stored energy never exceeds E / (1 - (Omega_max / 2)^2) = 5.25 E: checked.
//   1.1: z = -2.43 for the top mode (Omega = 2.2). Its growth is measured on a separate run
//        seeded with the exact top eigenvector, (-1)^i sin(pi X / 2L), and compared with the root.
// Why the energy check catches it at all: for a LINEAR system even an unstable leapfrog keeps
// the ledger's total 1/2 v^(n-1/2) . M v^(n+1/2) + 1/2 x^T K x exactly constant (the kinetic
// and stored parts grow as z^(2n) with opposite signs). What trips the check is the SVK
// nonlinearity: its part of the residual grows as z^(3n) strain^3 against the initial strain^2,
// so detection takes about log(1 / strain) / (3 log 2.43) = 5 steps plus the few the seed
// needs to settle onto the top mode: 7 here, ~16 from round-off-sized noise. (An exactly
// linear term would be caught only by overflow, ~800 steps in.)
// A fixed dt of 1.1 x the limit without allow_unstable must be refused by prepare().

#include "bar_case.hpp"
#include "check.hpp"

#include <Eigen/Dense>
#include <omp.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numbers>
#include <string>
#include <vector>

namespace {

using namespace cellspread;

constexpr double pi = std::numbers::pi;
constexpr int kCells = 40;
constexpr double kLength = 1.0e-3;  // m
constexpr double kDensity = 1000.0;  // kg/m^3

using verification::Bar;

/// The largest angular frequency of the assembled, linearised operator M^-1 K on the free
/// components, rad/s. K column j = -(f(X + d e_j) - f(X - d e_j)) / (2 d): the central
/// difference removes the quadratic SVK term, and d = 1e-6 h leaves the cubic one at 1e-12.
template <int dim>
double largest_frequency(Bar<dim>& bar) {
  BodyState<dim>& body = bar.state.bodies[0];
  std::vector<std::pair<int, int>> free_components;  // (node, component)
  for (int i = 0; i < static_cast<int>(body.x.size()); ++i) {
    for (int d = 0; d < dim; ++d) {
      if (!(body.fixed[i] & (1u << d))) free_components.emplace_back(i, d);
    }
  }
  const int n = static_cast<int>(free_components.size());
  const double step = 1e-6 * kLength / kCells;
  Eigen::MatrixXd scaled(n, n);  // M^-1/2 K M^-1/2
  BodyForces<dim> plus(1, std::vector<Vec<dim>>(body.x.size()));
  BodyForces<dim> minus(1, std::vector<Vec<dim>>(body.x.size()));
  for (int j = 0; j < n; ++j) {
    const auto [node, component] = free_components[j];
    for (auto* forces : {&plus, &minus}) std::fill((*forces)[0].begin(), (*forces)[0].end(), Vec<dim>::Zero());
    body.x[node][component] = body.reference.nodes[node][component] + step;
    bar.terms[0]->add_forces(bar.state, plus);
    body.x[node][component] = body.reference.nodes[node][component] - step;
    bar.terms[0]->add_forces(bar.state, minus);
    body.x[node][component] = body.reference.nodes[node][component];
    for (int i = 0; i < n; ++i) {
      const auto [row_node, row_component] = free_components[i];
      const double stiffness = -(plus[0][row_node][row_component] - minus[0][row_node][row_component]) / (2.0 * step);
      scaled(i, j) = stiffness / std::sqrt(body.mass[row_node] * body.mass[node]);
    }
  }
  const double asymmetry = (scaled - scaled.transpose()).norm() / scaled.norm();
  std::printf("  assembled operator: %d free components, relative asymmetry %.2e\n", n, asymmetry);
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> solver(0.5 * (scaled + scaled.transpose()),
                                                              Eigen::EigenvaluesOnly);
  return std::sqrt(solver.eigenvalues().maxCoeff());
}

/// Zero displacement and v_x = V (-1)^column envelope(X) on every free node: envelope 1 spreads
/// the seed over the top ~10 modes, envelope sin(pi X / 2L) is exactly the top eigenvector of
/// the chain, (-1)^i sin(i pi / 2N) = -sin(i (pi - pi / 2N)).
template <int dim>
void seed_alternating(Bar<dim>& bar, double speed, bool top_eigenvector) {
  BodyState<dim>& body = bar.state.bodies[0];
  const double h = kLength / kCells;
  for (std::size_t i = 0; i < body.x.size(); ++i) {
    body.x[i] = body.reference.nodes[i];
    body.v[i] = Vec<dim>::Zero();
    const double X = body.reference.nodes[i][0];
    const long column = std::lround(X / h);
    const double envelope = top_eigenvector ? std::sin(pi * X / (2.0 * kLength)) : 1.0;
    if (!(body.fixed[i] & 1u)) body.v[i][0] = (column % 2 == 0 ? 1.0 : -1.0) * speed * envelope;
  }
  bar.state.step = 0;
  bar.state.time = 0.0;
}

/// Amplitude of the alternating pattern in the displacement, m.
template <int dim>
double alternating_amplitude(const BodyState<dim>& body) {
  const double h = kLength / kCells;
  double sum = 0.0;
  double mass = 0.0;
  for (std::size_t i = 0; i < body.x.size(); ++i) {
    const long column = std::lround(body.reference.nodes[i][0] / h);
    sum += body.mass[i] * (column % 2 == 0 ? 1.0 : -1.0) * (body.x[i][0] - body.reference.nodes[i][0]);
    mass += body.mass[i];
  }
  return std::fabs(sum / mass);
}

template <int dim>
void run_case(verification::Checks& checks, const char* element_name) {
  const SvkMaterial material = svk_from_young_poisson(220.0e3, 0.493);
  const double wave_speed = svk_wave_speed(material, kDensity);
  const double h = kLength / kCells;
  const auto begin = std::chrono::steady_clock::now();
  std::string what;

  // 1. Reported against true critical step.
  Bar<dim> bar = verification::make_bar<dim>(kLength, kCells, material, kDensity);
  const double reported = bar.terms[0]->step_limits(bar.state)[0].dt;
  std::printf("%s: N = %d, h = %.4g m, c_p = %.9g m/s, reported critical step %.9e s\n", element_name, kCells, h,
              wave_speed, reported);
  const double omega_max = largest_frequency<dim>(bar);
  const double true_critical = 2.0 / omega_max;
  const double chain_ratio = std::cos(pi / (4.0 * kCells));
  std::printf("  true critical step 2 / omega_max = %.9e s, reported / true = %.12f, chain cos(pi/4N) = %.12f\n",
              true_critical, reported / true_critical, chain_ratio);
  what = element_name;
  checks.relative(what + " reported / true critical step vs cos(pi/4N)", reported / true_critical, chain_ratio, 1e-9,
                  "chain exact; K by central differences: O(d^2) 1e-12, round-off ulp(X) / d ~ 1e-8 per entry");
  what = element_name;
  checks.absolute(what + " reported step is conservative (0 = yes)", reported <= true_critical ? 0.0 : 1.0, 0.0, 0.0,
                  "a reported step above the true one would let an unstable run through");

  // 2. A fixed step of 1.1 x the limit is refused unless allowed; 0.9 x is accepted.
  {
    IntegratorOptions options;
    options.fixed_dt = 1.1 * reported;
    LeapfrogIntegrator<dim> integrator(bar.state, bar.terms, options);
    double refused = 0.0;
    try {
      integrator.prepare();
    } catch (const UnstableStepError& error) {
      refused = 1.0;
      std::printf("  1.1 x without allow_unstable refused: %s\n", error.what());
    }
    what = element_name;
    checks.absolute(what + " 1.1 x limit refused by prepare() (1 = yes)", refused, 1.0, 0.0,
                    "a fixed dt above a critical step is bad input");
  }

  // Seed strain V / c_p = 1e-6: the SVK cubic energy term, relative ~strain and amplified by
  // the up to 5x swing of stored energy at 0.9 x, leaves a ledger residual ~1e-5.
  const double seed_speed = 1e-6 * wave_speed;

  // 3. 0.9 x the limit: bounded for 1e5 steps.
  {
    seed_alternating<dim>(bar, seed_speed, false);
    const IntegratorOptions options = verification::unstable_fixed_step(0.9 * reported);
    LeapfrogIntegrator<dim> integrator(bar.state, bar.terms, options);
    integrator.initialize();
    const double initial = integrator.energies().initial_total;
    const long long steps = 100000;
    double max_stored = 0.0;
    double max_residual = 0.0;
    double failed = 0.0;
    try {
      for (long long n = 0; n < steps; ++n) {
        integrator.step();
        max_stored = std::max(max_stored, integrator.energies().stored / initial);
        max_residual = std::max(max_residual, std::fabs(integrator.energies().residual) / initial);
      }
    } catch (const SimulationFailure& failure) {
      failed = 1.0;
      std::printf("  0.9 x failed: %s\n", failure.what());
    }
    const double half_omega_dt = 0.5 * omega_max * options.fixed_dt;
    const double stored_bound = 1.0 / (1.0 - half_omega_dt * half_omega_dt);
    std::printf("  0.9 x: %lld steps, omega_max dt = %.6f, max stored / initial %.6f (bound %.6f), max |residual| / initial %.3e\n",
                bar.state.step, 2.0 * half_omega_dt, max_stored, stored_bound, max_residual);
    what = element_name;
    checks.absolute(what + " 0.9 x: SimulationFailure in 1e5 steps (0 = none)", failed, 0.0, 0.0,
                    "omega_max dt = 1.8 < 2: stable");
    what = element_name;
    checks.absolute(what + " 0.9 x: max stored energy / initial total", max_stored, 0.0, stored_bound,
                    "bounded by the conserved total: 1 / (1 - (omega_max dt / 2)^2)");
    what = element_name;
    // Near-linear: the ledger is exactly conserved by leapfrog, leaving the SVK nonlinearity,
    // ~10 x strain = 1e-5 (it halves and doubles with the seed), and round-off.
    checks.absolute(what + " 0.9 x: max |energy residual| / initial", max_residual, 0.0, 1e-4,
                    "near-linear: conserved up to the SVK nonlinearity ~10 x strain = 1e-5");
  }

  // 4. 1.1 x the limit, from the same initial state as at 0.9 x: caught within 50 steps.
  const double omega_dt = omega_max * 1.1 * reported;
  {
    seed_alternating<dim>(bar, seed_speed, false);
    const IntegratorOptions options = verification::unstable_fixed_step(1.1 * reported);
    LeapfrogIntegrator<dim> integrator(bar.state, bar.terms, options);
    integrator.initialize();
    long long caught_at = -1;
    std::string message;
    try {
      for (int n = 0; n < 50; ++n) integrator.step();
    } catch (const SimulationFailure& failure) {
      caught_at = failure.step();
      message = failure.what();
    }
    std::printf("  1.1 x: omega_max dt = %.6f; caught at step %lld: %s\n", omega_dt, caught_at, message.c_str());
    what = element_name;
    checks.absolute(what + " 1.1 x: caught as unstable (1 = yes)", caught_at > 0 ? 1.0 : 0.0, 1.0, 0.0,
                    "step() must throw SimulationFailure");
    what = element_name;
    checks.absolute(what + " 1.1 x: step at which it was caught", static_cast<double>(caught_at), 0.0, 50.0,
                    "requirement: within 50 steps");
    what = element_name;
    checks.absolute(what + " 1.1 x: message says unstable (1 = yes)",
                    message.find("unstable") != std::string::npos ? 1.0 : 0.0, 1.0, 0.0,
                    "the user must learn that the step is too large");
  }

  // 5. 1.1 x, the pure top mode at strain 1e-9 with the energy checks off: the growth per step
  //    is the leapfrog root. From x^0 = 0 the mode is A (z1^n - z2^n) with z1 z2 = 1, so the
  //    decaying root is down to (z2 / z1)^6 = 2.4e-5 by step 6 (a growth error < 1e-5 over
  //    steps 6..12); the strain reaches only 1e-9 x 2.43^12 = 4e-5 by step 12.
  {
    seed_alternating<dim>(bar, 1e-9 * wave_speed, true);
    IntegratorOptions options = verification::unstable_fixed_step(1.1 * reported);
    options.energy_growth_bound = std::numeric_limits<double>::infinity();
    options.kinetic_blowup_factor = std::numeric_limits<double>::infinity();
    LeapfrogIntegrator<dim> integrator(bar.state, bar.terms, options);
    integrator.initialize();
    std::vector<double> amplitudes{0.0};
    for (int n = 1; n <= 12; ++n) {
      integrator.step();
      amplitudes.push_back(alternating_amplitude(bar.state.bodies[0]));
    }
    const double b = 2.0 - omega_dt * omega_dt;
    const double predicted_growth = std::fabs(0.5 * (b - std::sqrt(b * b - 4.0)));
    const double measured_growth = std::pow(amplitudes[12] / amplitudes[6], 1.0 / 6.0);
    std::printf("  1.1 x: growth per step of the top mode measured %.9f, leapfrog root %.9f\n", measured_growth,
                predicted_growth);
    what = element_name;
    checks.relative(what + " 1.1 x: top-mode growth per step vs leapfrog root", measured_growth, predicted_growth, 1e-4,
                    "decaying root < 1e-5 left; SVK at strain < 4e-5 ~ 1e-5");
  }
  std::printf("%s: %.2f s\n", element_name,
              std::chrono::duration<double>(std::chrono::steady_clock::now() - begin).count());
}

}  // namespace

int main() {
  // Bars of 40 elements: a thread team costs more than it saves over 1e5 steps, and the
  // kernels' results do not depend on the thread count (fem/element_assembly.hpp).
  omp_set_num_threads(1);
  verification::Checks checks("stability_threshold (fixed-free bar on rollers at 0.9 and 1.1 x the critical step)");
  run_case<2>(checks, "quad4");
  run_case<3>(checks, "hex8");
  return checks.exit_code();
}
