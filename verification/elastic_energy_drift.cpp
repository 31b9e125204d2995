// Verification: energy conservation of the explicit central-difference integrator on an
// undamped St. Venant-Kirchhoff vibration, quad4 (plane strain) and hex8.
//
// A small block [0, L]^dim of the paper's substrate (E = 220 kPa, nu = 0.493, rho = 1000),
// fixed on its side x = 0 and free elsewhere, is set vibrating by an initial velocity field
// at zero displacement and integrated for 1e5 steps at HALF the critical step the term
// reports (IntegratorOptions::fixed_dt = 0.5 x limit). Nothing dissipates, so the ledger's
// balance residual (kinetic + stored - initial total) must stay below 1e-4 of the initial
// total over the whole run.
//
// Why this bound is meaningful and attainable: leapfrog is symplectic, so for a LINEAR system
// the ledger's kinetic form 1/2 v^(n-1/2) . M v^(n+1/2) plus 1/2 x^T K x is an exactly
// conserved quantity; for SVK what is left comes from the nonlinearity alone (it vanishes with
// the amplitude, as the near-linear runs show) and stays bounded. A drift would show a
// non-conservative force (an asymmetric stiffness, a force that is not -dPi/dx of the stored
// energy) or a kick/drift mismatch in the integrator.
//
// Why an initial VELOCITY: at zero displacement the forces f^0 vanish, so the starting half
// kick v^(1/2) = v^0 + dt/2 f^0/m changes nothing and the ledger's t = 0 total (with v^0 on
// both sides of the kinetic form) equals the conserved quantity exactly. From an initial
// displacement the ledger starts off by -dt^2/8 f^0 . M^-1 f^0 (printed, with its prediction,
// for the last case, which is informative only); that offset is constant, not a drift.
//
// The amplitude: peak strain ~ 2e-2, large enough for the SVK nonlinearity (quadratic in the
// displacement gradient) to matter, small enough that nothing comes near inversion. The same
// runs at 1/100 of the amplitude (near-linear) must conserve the ledger to round-off: that
// separates an integrator error from the nonlinear physics.

#include "cell/fluid_term.hpp"
#include "check.hpp"
#include "mesh/box.hpp"
#include "solver/leapfrog_integrator.hpp"
#include "substrate/elastic_term.hpp"
#include "substrate/svk_law.hpp"
#include "system_case.hpp"

#include <omp.h>

#include <algorithm>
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

struct DriftResult {
  double max_residual;       ///< max_n |residual_n| / initial total
  double final_residual;     ///< residual after the last step / initial total
  double max_drift;          ///< max_n |residual_n - residual_1| / initial total
  double start_offset;       ///< residual_1 / initial total
  double predicted_offset;   ///< -dt^2/8 f0 . M^-1 f0 / initial total
  double peak_strain;        ///< largest |u(X + h e_x) - u(X)| / h seen at the sampled steps
  std::vector<double> checkpoints;  ///< residual / initial total every tenth of the run
  double dt;
  double limit;
  double seconds;
  long long steps;
};

template <int dim>
DriftResult run_block(int cells, double velocity_amplitude, double displacement_amplitude, long long steps) {
  const SvkMaterial material = svk_from_young_poisson(220.0e3, 0.493);
  const double density = 1000.0;
  const double length = 1.0e-3;  // m
  Mesh<dim> mesh = make_box<dim>(Vec<dim>::Zero(), Vec<dim>::Constant(length), [&] {
    std::array<int, dim> counts;
    counts.fill(cells);
    return counts;
  }());

  BodyState<dim> body = fixtures::body_at_rest<dim>("block", mesh);
  for (const int node : mesh.node_sets.at("x-")) body.fixed[node] = kAllComponents;
  // A smooth field vanishing on the fixed side, with every component and a variation across
  // the block, so bending, stretching and shear modes are all excited.
  for (std::size_t i = 0; i < mesh.nodes.size(); ++i) {
    const Vec<dim> X = mesh.nodes[i] / length;
    Vec<dim> shape;
    shape[0] = 0.5 * std::cos(pi * X[1]);
    shape[1] = 1.0;
    if constexpr (dim == 3) shape[2] = 0.7 * std::sin(pi * X[1]);
    shape *= std::sin(0.5 * pi * X[0]);
    body.v[i] = velocity_amplitude * shape;
    body.x[i] = mesh.nodes[i] + displacement_amplitude * length * shape;
  }
  verification::SystemCase<dim> block;
  verification::add_body(block, std::move(body),
                         std::make_unique<SubstrateElasticTerm<dim>>(0, mesh, material, density));
  SystemState<dim>& state = block.state;
  ForceTerms<dim>& terms = block.terms;

  const double limit = terms[0]->step_limits(state)[0].dt;
  IntegratorOptions options;
  options.fixed_dt = 0.5 * limit;
  LeapfrogIntegrator<dim> integrator(state, terms, options);
  integrator.prepare();

  // The start-up offset the ledger is predicted to carry (initial displacement only).
  const BodyState<dim>& b = state.bodies[0];
  std::vector<Vec<dim>> f0(b.x.size(), Vec<dim>::Zero());
  {
    BodyForces<dim> forces{f0};
    terms[0]->add_forces(state, forces);
    f0 = forces[0];
  }
  double f_minv_f = 0.0;
  for (std::size_t i = 0; i < b.x.size(); ++i) {
    for (int d = 0; d < dim; ++d) {
      if (!(b.fixed[i] & (1u << d))) f_minv_f += f0[i][d] * f0[i][d] / b.mass[i];
    }
  }

  integrator.start();
  const double initial = integrator.energies().initial_total;
  const auto begin = std::chrono::steady_clock::now();
  DriftResult result{};
  result.dt = state.dt;
  result.limit = limit;
  result.predicted_offset = -state.dt * state.dt / 8.0 * f_minv_f / initial;
  double first = 0.0;
  for (long long n = 1; n <= steps; ++n) {
    integrator.step();
    const double residual = integrator.energies().residual / initial;
    if (n == 1) first = residual;
    result.max_residual = std::max(result.max_residual, std::fabs(residual));
    result.max_drift = std::max(result.max_drift, std::fabs(residual - first));
    if (n % (steps / 10) == 0) result.checkpoints.push_back(residual);
    if (n % 97 == 0) {
      const double h = length / cells;
      for (std::size_t i = 0; i + 1 < b.x.size(); ++i) {
        if (std::fabs(b.reference.nodes[i + 1][0] - b.reference.nodes[i][0] - h) > 1e-3 * h) continue;
        const Vec<dim> du = (b.x[i + 1] - b.reference.nodes[i + 1]) - (b.x[i] - b.reference.nodes[i]);
        result.peak_strain = std::max(result.peak_strain, du.norm() / h);
      }
    }
  }
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - begin).count();
  result.final_residual = integrator.energies().residual / initial;
  result.start_offset = first;
  result.steps = state.step;
  return result;
}

void report(const char* name, const DriftResult& r) {
  std::printf("%s: dt = %.6g s = %.3f x limit %.6g s, %lld steps, peak strain %.2e, %.2f s\n", name, r.dt,
              r.dt / r.limit, r.limit, r.steps, r.peak_strain, r.seconds);
  std::printf("%s: residual / initial: max %.3e, final %.3e, start-up offset %.3e (predicted %.3e), max drift from step 1 %.3e\n",
              name, r.max_residual, r.final_residual, r.start_offset, r.predicted_offset, r.max_drift);
  std::printf("%s: residual / initial at every tenth of the run:", name);
  for (const double value : r.checkpoints) std::printf(" %+.2e", value);
  std::printf("\n");
}

}  // namespace

int main() {
  // Blocks of 64 elements: a thread team costs more than it saves, and on a loaded machine a
  // descheduled team member stalls every one of the 1e5 steps. The kernels' results do not
  // depend on the thread count (fem/element_assembly.hpp), so this changes only the run time.
  omp_set_num_threads(1);
  verification::Checks checks("elastic_energy_drift (SVK block, fixed side, leapfrog at 0.5 x critical step, 1e5 steps)");
  const long long steps = 100000;
  // v0 = 0.1 m/s against c_s = sqrt(mu / rho) = 8.6 m/s gives peak strains ~2e-2.
  const char* reason = "requirement; what remains is the bounded SVK nonlinear oscillation (near-linear runs: 1e-10)";
  const DriftResult quad = run_block<2>(8, 0.1, 0.0, steps);
  report("quad4 8x8, initial velocity", quad);
  checks.absolute("quad4 max |energy residual| / initial total", quad.max_residual, 0.0, 1e-4, reason);
  const DriftResult hex = run_block<3>(4, 0.1, 0.0, steps);
  report("hex8 4x4x4, initial velocity", hex);
  checks.absolute("hex8 max |energy residual| / initial total", hex.max_residual, 0.0, 1e-4, reason);

  // The same at 1/100 of the amplitude (peak strain ~2e-4), 2e4 steps: close to linear, where
  // the ledger is conserved exactly by leapfrog, so what remains is the SVK nonlinearity
  // (at most first order in the strain: <= 1e-8 scaled from the runs above) and round-off
  // (positions carry 1e-16 L against displacements of ~1e-4 L: ~1e-12 per evaluation,
  // accumulating over 2e4 steps). This separates integrator error from the physics above.
  const char* linear_reason = "near-linear: ledger exact for leapfrog; nonlinearity <= 1e-8, round-off ~1e-10";
  const DriftResult quad_linear = run_block<2>(8, 1e-3, 0.0, steps / 5);
  report("quad4 8x8, small initial velocity", quad_linear);
  checks.absolute("quad4 near-linear max |residual| / initial", quad_linear.max_residual, 0.0, 1e-7, linear_reason);
  const DriftResult hex_linear = run_block<3>(4, 1e-3, 0.0, steps / 5);
  report("hex8 4x4x4, small initial velocity", hex_linear);
  checks.absolute("hex8 near-linear max |residual| / initial", hex_linear.max_residual, 0.0, 1e-7, linear_reason);

  // Not checked: from an initial displacement the ledger's t = 0 total uses v^0 on both sides
  // of the kinetic form while the conserved quantity has v^(-1/2) . v^(1/2), so the residual
  // starts at -dt^2/8 f0 . M^-1 f0 and stays there (printed with its prediction).
  const DriftResult quad_displaced = run_block<2>(8, 0.0, 5e-3, steps);
  report("quad4 8x8, initial displacement (informative)", quad_displaced);
  return checks.exit_code();
}
