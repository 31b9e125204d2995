// Verification: the contact friction (interfaces/contact_friction_term.hpp) on a stiff block
// sliding over a fixed substrate. The block (4 x 2 um, plane strain, and 4 x 3 x 2 um in 3D;
// E = 100 MPa, rho = 1000 kg/m^3) rests with its bottom 0.1 um above the slab's top, inside the
// contact band (w = 1), on rollers (its vertical motion held), and starts at v0 = 1 mm/s along x;
// the friction acts on its bottom faces. Nothing else acts along x, so its
// momentum obeys dP/dt = -zeta A v_bottom; while the block moves nearly rigidly (its shear wave
// crosses it in 1/100 of the decay time here), v_bottom = P / M and
//   P(t) = P0 exp(-zeta A t / M),
// A the bottom's area (its width per metre in 2D), M the block's mass. Checked: the decay rate
// measured over two decay times against zeta A / M, and the energy ledger (kinetic + stored +
// dissipated) closing.

#include "check.hpp"
#include "helpers/block_on_slab.hpp"
#include "helpers/bodies.hpp"
#include "interfaces/contact_friction_term.hpp"
#include "solver/leapfrog_integrator.hpp"
#include "substrate/elastic_term.hpp"

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <memory>
#include <string>

namespace {

using namespace cellspread;

constexpr double micron = 1e-6;

template <int dim>
void run_case(verification::Checks& checks) {
  const fixtures::BlockOnSlab<dim> scene = fixtures::block_on_slab<dim>(0.1 * micron, 2.0 * micron, 8);
  const Mesh<dim>& block = scene.block;
  const Mesh<dim>& slab = scene.slab;
  const Vec<dim>& lower = scene.lower;
  const Vec<dim>& upper = scene.upper;
  // The friction acts on the bottom alone: the sides reach into the band too, where they would
  // add their own drag.
  const auto& bottom = block.face_sets.at(dim == 2 ? "y-" : "z-");
  const double density = 1000.0;
  SystemState<dim> state;
  ForceTerms<dim> terms;
  auto elastic = std::make_unique<SubstrateElasticTerm<dim>>(0, block, svk_from_young_poisson(1e8, 0.3), density);
  state.bodies.push_back(fixtures::body_at_rest<dim>("cell", block, elastic->lumped_masses()));
  // On rollers (the vertical components held, as a weight would keep it down): a block dragged at
  // its bottom alone would otherwise start to roll, its bottom at rest while it turns.
  state.bodies[0].fixed.assign(block.nodes.size(), static_cast<std::uint8_t>(1u << (dim - 1)));
  terms.push_back(std::move(elastic));
  state.bodies.push_back(fixtures::body_at_rest<dim>("substrate", slab, 1e-12));
  state.bodies[1].fixed.assign(slab.nodes.size(), kAllComponents);  // a rigid, fixed substrate
  const double v0 = 1e-3;  // m/s
  for (Vec<dim>& v : state.bodies[0].v) v[0] = v0;
  // A: the bottom's area (m^2; m in 2D); M: the block's mass.
  double area = upper[0] - lower[0], mass = 0.0;
  if constexpr (dim == 3) area *= upper[1] - lower[1];
  for (const double m : state.bodies[0].mass) mass += m;
  // Decay time tau = M / (zeta A) = 2 us, 100 shear-wave transits (4 um at c_s = 196 m/s).
  const double tau = 2e-6;
  const ContactFrictionParams friction{mass / (area * tau), 0.3 * micron, 1.5 * micron, 2};
  terms.push_back(std::make_unique<ContactFrictionTerm<dim>>(0, bottom, 1, slab.face_sets.at("top"), friction));
  IntegratorOptions options;
  options.safety = 0.5;
  LeapfrogIntegrator<dim> integrator(state, terms, options);
  integrator.initialize();
  const auto momentum = [&] {
    double p = 0.0;
    for (std::size_t i = 0; i < state.bodies[0].v.size(); ++i) p += state.bodies[0].mass[i] * state.bodies[0].v[i][0];
    return p;
  };
  const double p0 = momentum();
  // Two decay times (the leapfrog's v lives at half steps: compare at t_n - dt / 2).
  while (state.time < 2.0 * tau) integrator.step();
  const double t_half = state.time - 0.5 * state.dt;
  const double measured_rate = -std::log(momentum() / p0) / t_half;
  const double expected_rate = friction.zeta * area / mass;
  std::printf("dim %d: zeta = %.4g Pa s/m, %lld steps of %.3g s; decay rate %.6e 1/s against zeta A / M = %.6e 1/s\n", dim,
              friction.zeta, state.step, state.dt, measured_rate, expected_rate);
  checks.relative(std::string(dim == 2 ? "2D" : "3D") + ": momentum decay rate (1/s)", measured_rate, expected_rate, 1e-3,
                  "the explicit drag on v^(n-1/2) decays by 1 - r dt per step: r reads high by r dt / 2 = 1.7e-4; the "
                  "block's shear lag (its wave crosses it in 1/100 of tau) adds less");
  const EnergyLedger& ledger = integrator.energies();
  checks.relative(std::string(dim == 2 ? "2D" : "3D") + ": energy ledger residual over the initial kinetic energy",
                  std::fabs(ledger.residual), 0.0, 1e-3, "the leapfrog's ledger closes to O(dt^2)",
                  0.5 * mass * v0 * v0);
}

}  // namespace

int main() {
  verification::Checks checks("contact_friction_sliding_block (a stiff block's momentum under contact friction)");
  run_case<2>(checks);
  run_case<3>(checks);
  return checks.exit_code();
}
