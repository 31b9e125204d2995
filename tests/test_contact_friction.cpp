// The contact friction (interfaces/contact_friction_term.hpp): its forces are minus the velocity
// gradient of its Rayleigh function, they sum to zero (the reaction is on the substrate), its
// dissipation is -sum f . v >= 0, free faces feel none, and its critical step is the two-mass
// damper's. The sliding block against its momentum decay is
// verification/contact_friction_sliding_block.cpp.

#include "adhesion/adhesion_term.hpp"
#include "helpers/bodies.hpp"
#include "helpers/block_on_slab.hpp"
#include "helpers/jitter.hpp"
#include "interfaces/contact_friction_term.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

namespace cellspread {
namespace {

constexpr double micron = 1e-6;

ContactFrictionParams test_friction() {
  return {2.0e4, 0.3 * micron, 1.5 * micron, 2};  // zeta Pa s/m; the tension tests' band
}

/// A block (4 um wide, 2 um high) whose bottom dips into the band over a slab, every node
/// jittered (the bottom then spans w = 1 and the band), cell and substrate moving at random.
template <int dim>
SystemState<dim> sliding_block(unsigned seed) {
  fixtures::BlockOnSlab<dim> scene = fixtures::block_on_slab<dim>(0.5 * micron, 2.0 * micron);
  scene.block.nodes = fixtures::jittered<dim>(scene.block.nodes, 0.2 * micron, seed);
  SystemState<dim> state;
  state.bodies.push_back(fixtures::body_at_rest<dim>("cell", scene.block, 1e-15));
  state.bodies.push_back(fixtures::body_at_rest<dim>("substrate", scene.slab, 1e-15));
  state.bodies[1].x = fixtures::jittered<dim>(state.bodies[1].x, 0.05 * micron, seed + 1u);
  state.bodies[0].v = fixtures::random_field<dim>(state.bodies[0].x.size(), 1e-3, seed + 2u);  // m/s
  state.bodies[1].v = fixtures::random_field<dim>(state.bodies[1].x.size(), 1e-3, seed + 3u);
  return state;
}

template <int dim>
ContactFrictionTerm<dim> term_for(const SystemState<dim>& state) {
  return ContactFrictionTerm<dim>(0, state.bodies[0].reference.face_sets.at("outer"), 1,
                                  state.bodies[1].reference.face_sets.at("top"), test_friction());
}

template <int dim>
void expect_forces_are_minus_rayleigh_gradient(unsigned seed) {
  SystemState<dim> state = sliding_block<dim>(seed);
  ContactFrictionTerm<dim> term = term_for(state);
  BodyForces<dim> forces = fixtures::zero_forces(state);
  term.add_forces(state, forces);
  double largest = 0.0, power = 0.0;
  Vec<dim> total = Vec<dim>::Zero();
  for (std::size_t b = 0; b < 2; ++b) {
    for (std::size_t i = 0; i < forces[b].size(); ++i) {
      largest = std::max(largest, forces[b][i].norm());
      total += forces[b][i];
      power += forces[b][i].dot(state.bodies[b].v[i]);
    }
  }
  ASSERT_GT(largest, 0.0);
  // f = -dR/dv, R = dissipation / 2 quadratic in v: central differences are exact up to
  // round-off (1e-16 R / step against the forces).
  const double step = 1e-6;  // m/s, 1e-3 of the velocities
  for (std::size_t b = 0; b < 2; ++b) {
    for (std::size_t i = 0; i < forces[b].size(); ++i) {
      for (int d = 0; d < dim; ++d) {
        const double saved = state.bodies[b].v[i][d];
        state.bodies[b].v[i][d] = saved + step;
        const double plus = 0.5 * term.energy(state).dissipation_rate;
        state.bodies[b].v[i][d] = saved - step;
        const double minus = 0.5 * term.energy(state).dissipation_rate;
        state.bodies[b].v[i][d] = saved;
        EXPECT_NEAR(forces[b][i][d], -(plus - minus) / (2.0 * step), 1e-8 * largest) << b << " " << i << " " << d;
      }
    }
  }
  // The reaction is on the substrate: the forces sum to zero (round-off of a few hundred terms).
  EXPECT_LT(total.norm(), 1e-13 * largest * static_cast<double>(forces[0].size()));
  // Vertical components: none (the slip is horizontal).
  for (const auto& body : forces) {
    for (const Vec<dim>& f : body) EXPECT_EQ(f[dim - 1], 0.0);
  }
  // The power of the forces is minus the dissipation 2R (R homogeneous of degree 2 in v), and it is > 0.
  const double dissipation = term.energy(state).dissipation_rate;
  EXPECT_GT(dissipation, 0.0);
  EXPECT_NEAR(power, -dissipation, 1e-12 * dissipation);
}

TEST(ContactFriction, ForcesAreMinusTheRayleighGradient2D) { expect_forces_are_minus_rayleigh_gradient<2>(3u); }
TEST(ContactFriction, ForcesAreMinusTheRayleighGradient3D) { expect_forces_are_minus_rayleigh_gradient<3>(4u); }

TEST(ContactFriction, AFreeCellFeelsNone) {
  SystemState<3> state = sliding_block<3>(5u);
  for (Vec<3>& x : state.bodies[0].x) x[2] += 2.0 * micron;  // lifted above the band
  ContactFrictionTerm<3> term = term_for(state);
  BodyForces<3> forces = fixtures::zero_forces(state);
  term.add_forces(state, forces);
  for (const auto& body : forces) {
    for (const Vec<3>& f : body) EXPECT_EQ(f.norm(), 0.0);
  }
  EXPECT_EQ(term.energy(state).dissipation_rate, 0.0);
}

TEST(ContactFriction, CriticalStepIsTheTwoMassDampers) {
  SystemState<2> state = sliding_block<2>(6u);
  const ContactFrictionTerm<2> term = term_for(state);
  const double m_cell = smallest_areal_mass<2>(state.bodies[0], state.bodies[0].reference.face_sets.at("outer"), 2);
  const double m_top = smallest_areal_mass<2>(state.bodies[1], state.bodies[1].reference.face_sets.at("top"), 2);
  const auto limits = term.step_limits(state);
  ASSERT_EQ(limits.size(), 1u);
  EXPECT_EQ(limits[0].mechanism, "contact_friction");
  EXPECT_DOUBLE_EQ(limits[0].dt, 2.0 / (test_friction().zeta * (1.0 / m_cell + 1.0 / m_top)));
}

TEST(ContactFriction, RejectsBadInput) {
  const SystemState<2> state = sliding_block<2>(7u);
  const auto& outer = state.bodies[0].reference.face_sets.at("outer");
  const auto& top = state.bodies[1].reference.face_sets.at("top");
  ContactFrictionParams bad = test_friction();
  bad.zeta = 0.0;
  EXPECT_THROW(ContactFrictionTerm<2>(0, outer, 1, top, bad), std::invalid_argument);
  bad = test_friction();
  bad.contact_transition = 0.0;
  EXPECT_THROW(ContactFrictionTerm<2>(0, outer, 1, top, bad), std::invalid_argument);
  EXPECT_THROW(ContactFrictionTerm<2>(0, outer, 0, top, test_friction()), std::invalid_argument);
}

}  // namespace
}  // namespace cellspread
