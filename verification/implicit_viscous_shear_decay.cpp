// Verification: the implicit (IMEX) viscosity of the cell fluid, time.implicit_viscosity
// (solver/implicit_kick.hpp), on the shear mode of viscous_shear_decay.cpp, hex8.
//
// A block 0 <= x, z <= 2h, -L/2 <= y <= L/2 starts with v_x = U sin(pi y / L); the flow is
// isochoric, the pressure vanishes, and the mode decays as exp(-nu k^2 t), k = pi / L (rollers
// in y on the x-sides supply the traction sigma_xy e_y there; see viscous_shear_decay.cpp).
//
// The fluid is made viscosity-dominated, mu = 1 Pa s (100x the cell's), so that the explicit
// viscous limit l^2 / (2 d nu) = 6.5e-11 s lies 20x below the acoustic limit l / c = 1.33e-9 s.
// The implicit run takes 0.5 x the acoustic limit, 10x the explicit viscous limit:
//   - backward Euler in the viscosity multiplies the discrete eigenmode by 1 / (1 + nu k_h^2 dt)
//     per kick, so the measured rate is ln(1 + nu k_h^2 dt) / dt to the conjugate gradients'
//     tolerance (1e-9 relative residual), with k_h = (2/h) sin(k h / 2) from the lumped masses;
//   - against the continuum rate nu k^2 the errors are -(k h)^2 / 12 (lumped mass, -3.2e-3) and
//     -nu k^2 dt / 2 (backward Euler, -3.3e-2 at this dt): 5 % is the requirement;
//   - the energy ledger books the implicit viscous work exactly for a linear system, so its
//     residual stays at the solver tolerance, far below the dissipated energy;
//   - the explicit scheme at the same fixed step must fail, caught by the engine.

#include "check.hpp"
#include "shear_mode_case.hpp"
#include "solver/leapfrog_integrator.hpp"

#include <omp.h>

#include <cmath>
#include <cstdio>
#include <memory>
#include <numbers>
#include <string>
#include <vector>

namespace {

using namespace cellspread;

constexpr double pi = std::numbers::pi;
constexpr int dim = 3;

}  // namespace

int main() {
  omp_set_num_threads(1);  // a few hundred nodes; results do not depend on the thread count
  verification::Checks checks("implicit_viscous_shear_decay (IMEX viscosity at 10x the explicit viscous limit)");
  const CellFluid fluid{2.2e8, 1.0};  // Pa, Pa s
  const double density = 1000.0;
  const double height = 10.0e-6;
  const int cells_across = 16;
  const double h = height / cells_across;
  const double speed = 1.0e-4;
  const double nu = fluid.viscosity / density;
  const double k = pi / height;
  const double rate = nu * k * k;

  auto block = verification::make_shear_block<dim>(fluid, density, height, cells_across, speed);
  IntegratorOptions options;
  options.implicit_viscosity = true;
  LeapfrogIntegrator<dim> integrator(block.state, block.terms, options);
  integrator.initialize();
  const double dt = block.state.dt;
  const double viscous_limit = h * h / (2.0 * dim * nu);
  std::vector<double> times, logs;
  while (block.state.time < 1.0 / rate) {
    integrator.step();
    times.push_back(block.state.time + 0.5 * block.state.dt);
    logs.push_back(std::log(verification::shear_amplitude(block)));
  }
  // The rate from the first and last samples (the mode is exact: a straight line in log).
  const double measured = -(logs.back() - logs.front()) / (times.back() - times.front());
  const double kh = 2.0 / h * std::sin(0.5 * k * h);
  const double discrete = std::log1p(nu * kh * kh * dt) / dt;
  const EnergyLedger& ledger = integrator.energies();
  std::printf("dt = %.4g s = %.2f x the explicit viscous limit %.4g s (binding %s), %lld steps, %d CG iterations "
              "in the last kick\n",
              dt, dt / viscous_limit, viscous_limit, integrator.binding_limit().mechanism.c_str(),
              block.state.step, integrator.implicit_kick().iterations());
  std::printf("rate %.9g 1/s, discrete backward Euler %.9g, continuum nu k^2 %.9g; ledger residual %.3e J of "
              "%.3e J dissipated\n",
              measured, discrete, rate, ledger.residual, ledger.dissipated);
  checks.relative("step / explicit viscous limit", dt / viscous_limit, 10.25, 1e-2,
                  "0.5 x the acoustic limit l / c over l^2 / (2 d nu): 10.25 by construction");
  checks.relative("decay rate vs discrete ln(1 + nu k_h^2 dt) / dt", measured, discrete, 1e-6,
                  "an exact discrete eigenmode; CG stops at 1e-9 relative residual, the tilting x-sides "
                  "change the rate at gamma^2 ~ 1e-9");
  checks.relative("decay rate vs nu k^2", measured, rate, 5e-2,
                  "requirement; expected -3.2e-3 (lumped mass) -3.3e-2 (backward Euler at nu k^2 dt = 0.066)");
  checks.absolute("|ledger residual| / dissipated", std::fabs(ledger.residual) / ledger.dissipated, 0.0, 1e-6,
                  "the implicit work is booked exactly for a linear system; what is left is the CG tolerance");

  // The explicit scheme at the same step: caught, not silent.
  auto explicit_block = verification::make_shear_block<dim>(fluid, density, height, cells_across, speed);
  IntegratorOptions explicit_options;
  explicit_options.fixed_dt = dt;
  explicit_options.allow_unstable = true;
  LeapfrogIntegrator<dim> explicit_integrator(explicit_block.state, explicit_block.terms, explicit_options);
  explicit_integrator.initialize();
  bool failed = false;
  std::string message;
  try {
    while (explicit_block.state.time < 1.0 / rate) explicit_integrator.step();
  } catch (const SimulationFailure& failure) {
    failed = true;
    message = failure.what();
  }
  std::printf("explicit at the same step: %s\n", failed ? message.c_str() : "ran through");
  const bool named = message.find("unstable") != std::string::npos;
  checks.absolute("explicit scheme at 10x its viscous limit fails as unstable (1 = caught)",
                  failed && named ? 1.0 : 0.0, 1.0, 0.0,
                  "forward Euler in the viscosity is unstable beyond its limit; the engine must say so, before "
                  "the mode overflows");
  return checks.exit_code();
}
