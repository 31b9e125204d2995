// Interface tensions (core/interfaces/tension_term.hpp): forces against finite differences of
// the energy, translation invariance, the tension energy of a box, Young's balance at a
// straight contact line (Eq. 1 and 3) and thread-count independence.

#include "helpers/bodies.hpp"
#include "helpers/block_on_slab.hpp"
#include "helpers/jitter.hpp"
#include "interfaces/tension_term.hpp"
#include "mesh/box.hpp"
#include "mesh/generators.hpp"

#include <gtest/gtest.h>
#include <omp.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <functional>
#include <numbers>
#include <random>
#include <stdexcept>
#include <vector>

namespace cellspread {
namespace {

using fixtures::body_at_rest;
using fixtures::zero_forces;

constexpr double micron = 1e-6;
constexpr double radius = 5.0 * micron;  // the paper's cell

/// The paper's gamma_cm and gamma_cs, gamma_ms for a 60 degree Young angle (audit), the
/// printed gamma_actin; a contact band of 0.3 + 1.5 um (wide enough that several faces of the
/// coarse test meshes fall inside it).
TensionParams test_params() {
  TensionParams p;
  p.gamma_cm = 7.28e-2;
  p.gamma_cs = 1.35e-2;
  p.gamma_ms = 4.99e-2;
  p.gamma_actin = 6.3e-2;
  p.actin_on_time = 1e-6;
  p.contact_gap = 0.3 * micron;
  p.contact_transition = 1.5 * micron;
  p.quadrature_order = 2;
  return p;
}

/// A cell resting on a substrate with part of its bottom flattened into contact: a ball of
/// radius 5 um whose bottom dips 0.6 um below the substrate's top, nodes below the top + 0.1 um
/// squeezed onto a layer 0.1-0.2 um above it; then every cell node and every top node jittered
/// randomly by up to `jitter` in each component (the top is no longer flat).
template <int dim>
SystemState<dim> resting_cell(int core_cells, int shell_layers, double jitter, unsigned seed, bool with_substrate) {
  const double thickness = 3.0 * micron;
  Vec<dim> center = Vec<dim>::Zero();
  center[0] = 0.37 * micron;  // off the substrate's axis: nothing may rely on symmetry
  center[dim - 1] = thickness + radius - 0.6 * micron;
  Mesh<dim> cell = make_ball<dim>(BallSpec{radius, core_cells, shell_layers, 0.4, 1.0}, center);
  const double floor = thickness + 0.1 * micron;
  for (Vec<dim>& x : cell.nodes) {
    if (x[dim - 1] < floor) x[dim - 1] = floor + 0.1 * (floor - x[dim - 1]);
  }
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> noise(-jitter, jitter);
  for (Vec<dim>& x : cell.nodes) {
    for (int d = 0; d < dim; ++d) x[d] += noise(rng);
  }
  SystemState<dim> state;
  state.bodies.push_back(body_at_rest<dim>("cell", cell, 1.0));
  if (with_substrate) {
    Mesh<dim> slab = make_substrate<dim>(SlabSpec{15.0 * micron, thickness, 4, 2, 1, 0.4, 1.0});
    for (const int node : slab.node_sets.at("top")) {
      for (int d = 0; d < dim; ++d) slab.nodes[node][d] += noise(rng);
    }
    state.bodies.push_back(body_at_rest<dim>("substrate", slab, 1.0));
  }
  return state;
}

template <int dim>
TensionTerm<dim> term_for(const SystemState<dim>& state, const TensionParams& params) {
  const bool with_substrate = state.bodies.size() > 1;
  return TensionTerm<dim>(0, state.bodies[0].reference.face_sets.at("outer"), with_substrate ? 1 : -1,
                          with_substrate ? state.bodies[1].reference.face_sets.at("top")
                                         : std::vector<typename Mesh<dim>::Face>{},
                          params, 1000.0);
}

/// Every nodal force component of every body against -dE/dx by central differences, but those
/// `held` names (body, node, component); returns the worst |F - F_fd| / max |F|.
template <int dim>
double expect_forces_match_energy(TensionTerm<dim>& term, SystemState<dim> state,
                                  const std::function<bool(std::size_t, std::size_t, int)>& held = nullptr) {
  BodyForces<dim> forces = zero_forces(state);
  term.add_forces(state, forces);
  double scale = 0.0;
  for (const auto& body_forces : forces) {
    for (const Vec<dim>& f : body_forces) scale = std::max(scale, f.cwiseAbs().maxCoeff());
  }
  EXPECT_GT(scale, 0.0);
  // Step 1e-6 of the cell's face size (~1 um): truncation (eps/l)^2 ~ 1e-12 and round-off
  // 1e-16 E / eps ~ 1e-16 (faces) l / eps ~ 1e-8 of a nodal force, both far below the
  // 1e-6 tolerance; a quadrature point would have to lie within eps of a kink of w'' (the
  // smooth step is only C1) or of a top-face edge (h is C0 there) to spoil it.
  const double eps = 1e-6 * micron;
  int checked = 0;
  double worst = 0.0;
  for (std::size_t b = 0; b < state.bodies.size(); ++b) {
    for (std::size_t i = 0; i < state.bodies[b].x.size(); ++i) {
      for (int d = 0; d < dim; ++d) {
        if (held && held(b, i, d)) continue;
        const double saved = state.bodies[b].x[i][d];
        state.bodies[b].x[i][d] = saved + eps;
        const double plus = term.energy(state).stored;
        state.bodies[b].x[i][d] = saved - eps;
        const double minus = term.energy(state).stored;
        state.bodies[b].x[i][d] = saved;
        const double fd = -(plus - minus) / (2.0 * eps);
        worst = std::max(worst, std::fabs(forces[b][i][d] - fd) / scale);
        EXPECT_NEAR(forces[b][i][d], fd, 1e-6 * scale) << "body " << b << " node " << i << " component " << d;
        ++checked;
      }
    }
  }
  EXPECT_GT(checked, 0);
  return worst;
}

/// Faces fully in contact (mean w = 1), in the band (0 < w < 1) and free (w = 0).
template <int dim>
std::array<int, 3> contact_census(const TensionTerm<dim>& term, const SystemState<dim>& state) {
  std::array<int, 3> census{0, 0, 0};
  for (const double w : term.contact_weights(state)) {
    if (w == 1.0) {
      ++census[0];
    } else if (w > 0.0) {
      ++census[1];
    } else {
      ++census[2];
    }
  }
  return census;
}

/// test_params with the actin tension polarised (a = 0.6 towards phi_p), and its frame: about
/// the cell's axis (resting_cell's x = 0.37 um) with R_p = 3 um, so that part of the contact band
/// lies beyond it, where the tension is clamped.
TensionParams polarised_params(double polarity) {
  TensionParams p = test_params();
  p.actin_asymmetry = 0.6;
  p.actin_polarity = polarity;
  return p;
}

template <int dim>
ActinFrame<dim> test_frame() {
  ActinFrame<dim> frame;
  frame.centre[0] = 0.37 * micron;
  frame.radius = 3.0 * micron;
  return frame;
}

template <int dim>
void check_gradient(int core_cells, int shell_layers, unsigned seed, const TensionParams& params = test_params()) {
  SystemState<dim> state = resting_cell<dim>(core_cells, shell_layers, 0.05 * micron, seed, true);
  // The substrate deformed away from its reference (x != X), so that its feet's reference
  // positions move with M != I (a polarised actin tension reads them).
  state.bodies[1].x = fixtures::jittered<dim>(state.bodies[1].x, 0.05 * micron, seed + 100u);
  TensionTerm<dim> term = term_for(state, params);
  term.set_actin_frame(test_frame<dim>());
  const auto census = contact_census(term, state);
  EXPECT_GT(census[0], 0) << "no face in contact";
  EXPECT_GT(census[1], 0) << "no face in the transition band";
  EXPECT_GT(census[2], 0) << "no free face";
  for (const double time : {0.0, 2e-6}) {  // actin off, then on (actin_on_time = 1 us)
    state.time = time;
    expect_forces_match_energy(term, state);
  }
  // Switching actin on lowers E by gamma_actin times the covered area (dE/dgamma_line), each
  // point's area weighted by gamma_actin(X) / gamma_actin when the tension is polarised.
  state.time = 2e-6;
  const double covered = term.covered_area(state, params.actin_asymmetry > 0.0);
  EXPECT_GT(covered, 0.0);
  state.time = 0.0;
  const double before = term.energy(state).stored;
  state.time = 2e-6;
  const double after = term.energy(state).stored;
  // Round-off on E (~1e-16 x hundreds of faces) against a change of ~5 percent of E.
  EXPECT_NEAR(after - before, -params.gamma_actin * covered, 1e-10 * before);
}

/// resting_cell<2> in (r, z): the meridional half of the ball centred on the axis over the
/// meridional half of the slab, flattened and jittered alike except that nodes on the axis keep
/// r = 0 (the scene holds them radially).
SystemState<2> resting_cell_meridian(int core_cells, int shell_layers, double jitter, unsigned seed) {
  const double thickness = 3.0 * micron;
  const Vec<2> center(0.0, thickness + radius - 0.6 * micron);
  Mesh<2> cell = meridional_half(make_ball<2>(BallSpec{radius, core_cells, shell_layers, 0.4, 1.0}, center));
  const double floor = thickness + 0.1 * micron;
  for (Vec<2>& x : cell.nodes) {
    if (x[1] < floor) x[1] = floor + 0.1 * (floor - x[1]);
  }
  Mesh<2> slab = meridional_half(make_substrate<2>(SlabSpec{15.0 * micron, thickness, 4, 2, 1, 0.4, 1.0}));
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> noise(-jitter, jitter);
  for (Vec<2>& x : cell.nodes) {
    if (x[0] != 0.0) x[0] += noise(rng);
    x[1] += noise(rng);
  }
  for (const int node : slab.node_sets.at("top")) {
    if (slab.nodes[node][0] != 0.0) slab.nodes[node][0] += noise(rng);
    slab.nodes[node][1] += noise(rng);
  }
  SystemState<2> state;
  state.bodies.push_back(body_at_rest<2>("cell", cell, 1.0));
  state.bodies.push_back(body_at_rest<2>("substrate", slab, 1.0));
  return state;
}

TEST(TensionContactWeight, SmoothStepIsC1) {
  const double gc = 0.3, t = 1.5;
  EXPECT_EQ(contact_weight(0.0, gc, t).w, 1.0);
  EXPECT_EQ(contact_weight(gc, gc, t).w, 1.0);
  EXPECT_EQ(contact_weight(gc + t, gc, t).w, 0.0);
  EXPECT_EQ(contact_weight(10.0, gc, t).w, 0.0);
  EXPECT_DOUBLE_EQ(contact_weight(gc + 0.5 * t, gc, t).w, 0.5);
  // Derivative continuous at both ends (-> 0) and equal to finite differences inside:
  // h = 1e-6 on a cubic of unit scale, truncation ~1e-12, round-off ~1e-10.
  EXPECT_NEAR(contact_weight(gc + 1e-9, gc, t).dw_dg, 0.0, 1e-8);
  EXPECT_NEAR(contact_weight(gc + t - 1e-9, gc, t).dw_dg, 0.0, 1e-8);
  for (const double g : {0.4, 0.9, 1.3, 1.7}) {
    const double h = 1e-6;
    const double fd = (contact_weight(g + h, gc, t).w - contact_weight(g - h, gc, t).w) / (2 * h);
    EXPECT_NEAR(contact_weight(g, gc, t).dw_dg, fd, 1e-8);
  }
}

TEST(TensionTerm, ForcesAreMinusEnergyGradient2D) {
  check_gradient<2>(8, 2, 11);
  check_gradient<2>(6, 3, 12);
}

TEST(TensionTerm, ForcesAreMinusEnergyGradient3D) {
  check_gradient<3>(4, 2, 21);
  check_gradient<3>(3, 2, 22);
}

// The polarised actin tension (a = 0.6), read at the feet's reference positions on a jittered
// top (M != I): its forces on the cell and, through the feet, on the substrate's top nodes.
TEST(TensionTerm, PolarisedActinForcesAreMinusEnergyGradient2D) {
  check_gradient<2>(8, 2, 13, polarised_params(0.0));           // front at +x
  check_gradient<2>(6, 3, 14, polarised_params(std::acos(-1.0)));  // front at -x
}

/// A block (4 x 3 um, or 4 um wide in 2D; 2 um high) resting 0.1 um above a flat, undeformed
/// slab: its bottom fully in contact (w = 1), its sides vertical (no covered area), its top beyond
/// the band. The polarised actin adds to the cell's net force int grad gamma dA over the bottom,
/// which is the line integral of gamma(X) n along the contact line (divergence theorem; exact on
/// straight edges for the linear gamma, each edge's integral its midpoint value times its length),
/// and the substrate takes minus it.
template <int dim>
void expect_net_actin_force_is_the_line_integral(double polarity) {
  const fixtures::BlockOnSlab<dim> scene = fixtures::block_on_slab<dim>(0.1 * micron, 2.0 * micron);
  const Vec<dim>& lower = scene.lower;
  const Vec<dim>& upper = scene.upper;
  const auto& outer = scene.block.face_sets.at("outer");
  SystemState<dim> state;
  state.bodies.push_back(body_at_rest<dim>("cell", scene.block, 1.0));
  state.bodies.push_back(body_at_rest<dim>("substrate", scene.slab, 1.0));
  state.time = 2e-6;  // actin on
  ActinFrame<dim> frame;
  frame.centre[0] = 0.2 * micron;
  if constexpr (dim == 3) frame.centre[1] = -0.3 * micron;
  frame.radius = 5.0 * micron;  // |xi| < 1 over the whole bottom: no clamping
  const auto net_forces = [&](const TensionParams& params) {
    TensionTerm<dim> term(0, outer, 1, state.bodies[1].reference.face_sets.at("top"), params, 1000.0);
    term.set_actin_frame(frame);
    BodyForces<dim> forces = zero_forces(state);
    term.add_forces(state, forces);
    std::array<Vec<dim>, 2> net{Vec<dim>::Zero(), Vec<dim>::Zero()};
    for (int b = 0; b < 2; ++b) {
      for (const Vec<dim>& f : forces[b]) net[b] += f;
    }
    return net;
  };
  const TensionParams polarised = polarised_params(polarity);
  const auto with = net_forces(polarised);
  const auto without = net_forces(test_params());
  // The line integral: the bottom's edges (2D: its two end points, n = -+e_x, "length" 1 m).
  Vec<dim> expected = Vec<dim>::Zero();
  const auto gamma = [&](const Vec<dim>& X) { return actin_tension<dim>(polarised, frame, X, state.time).value; };
  if constexpr (dim == 2) {
    expected[0] = gamma(Vec<2>(upper[0], 0.0)) - gamma(Vec<2>(lower[0], 0.0));
  } else {
    const double lx = upper[0] - lower[0], ly = upper[1] - lower[1];
    expected += gamma(Vec<3>(upper[0], 0.0, 0.0)) * ly * Vec<3>::UnitX() - gamma(Vec<3>(lower[0], 0.0, 0.0)) * ly * Vec<3>::UnitX();
    expected += gamma(Vec<3>(0.0, upper[1], 0.0)) * lx * Vec<3>::UnitY() - gamma(Vec<3>(0.0, lower[1], 0.0)) * lx * Vec<3>::UnitY();
  }
  const Vec<dim> on_cell = with[0] - without[0];
  ASSERT_GT(expected.norm(), 0.0);
  // Round-off of sums over a few hundred quadrature points: 1e-10 relative holds with room.
  EXPECT_NEAR((on_cell - expected).norm(), 0.0, 1e-10 * expected.norm())
      << "cell " << on_cell.transpose() << " line integral " << expected.transpose();
  EXPECT_NEAR((with[1] - without[1] + expected).norm(), 0.0, 1e-10 * expected.norm());
}

// After a drift the frame moves to the footprint (centroid, radius of a disc of its area) and the
// energy's change at the same positions is booked as the active cell's work: stored and external
// work move together, so the ledger stays closed. A checkpoint carries the frame.
TEST(TensionTerm, PolarisedActinFrameFollowsTheFootprintAndBooksItsWork) {
  SystemState<3> state = resting_cell<3>(4, 2, 0.05 * micron, 25, true);
  state.bodies[1].x = fixtures::jittered<3>(state.bodies[1].x, 0.05 * micron, 125u);
  state.time = 2e-6;  // actin on
  TensionTerm<3> term = term_for(state, polarised_params(0.7));
  ActinFrame<3> start;
  start.centre = Vec<3>(-1.0 * micron, 0.5 * micron, 0.0);  // off the footprint
  start.radius = 2.0 * micron;
  term.set_actin_frame(start);
  const TermEnergy before = term.energy(state);
  term.advance(state, 1e-9);
  const TermEnergy after = term.energy(state);
  const ActinFrame<3>& frame = term.actin_frame();
  // The footprint lies about the cell's axis (x = 0.37 um) within the jitter and the flattening's asymmetry.
  EXPECT_NEAR(frame.centre[0], 0.37 * micron, 0.2 * micron);
  EXPECT_NEAR(frame.centre[1], 0.0, 0.2 * micron);
  // Its radius is that of a disc of the covered area (two summation orders: round-off).
  EXPECT_NEAR(frame.radius, std::sqrt(term.covered_area(state) / std::numbers::pi), 1e-12 * frame.radius);
  // The move changed E (the frame moved by ~1.4 um) and booked exactly that as work.
  EXPECT_GT(std::fabs(after.stored - before.stored), 1e-6 * std::fabs(before.stored));
  EXPECT_NEAR(after.external_work - before.external_work, after.stored - before.stored, 1e-12 * std::fabs(before.stored));
  // A checkpoint's state restores the frame and its work.
  TensionTerm<3> resumed = term_for(state, polarised_params(0.7));
  resumed.restore_internal_state(term.internal_state());
  EXPECT_EQ(resumed.actin_frame().centre, frame.centre);
  EXPECT_EQ(resumed.actin_frame().radius, frame.radius);
  EXPECT_EQ(resumed.energy(state).external_work, after.external_work);
}

// A turning cell: the first frame update at or after actin_turn_time points the front along the
// new polarity, the jump of E at fixed positions is booked as work, the forces are those of the new
// polarity, and a checkpoint carries the turn.
TEST(TensionTerm, PolarisedActinTurnsAtItsTimeAndBooksItsWork) {
  SystemState<3> state = resting_cell<3>(4, 2, 0.05 * micron, 25, true);
  state.bodies[1].x = fixtures::jittered<3>(state.bodies[1].x, 0.05 * micron, 125u);
  state.time = 2e-6;  // actin on
  TensionParams turning = polarised_params(0.7);
  turning.actin_turn_time = 3e-6;
  turning.actin_turn_polarity = 0.7 + 0.5 * std::numbers::pi;  // a quarter turn to the left
  TensionTerm<3> term = term_for(state, turning);
  ActinFrame<3> start;
  start.radius = 2.0 * micron;
  term.set_actin_frame(start);
  term.advance(state, 1e-9);  // before the turn time: the frame follows the footprint only
  EXPECT_FALSE(term.actin_frame().turned);
  const TermEnergy before = term.energy(state);
  state.time = 3e-6;
  term.advance(state, 1e-9);
  EXPECT_TRUE(term.actin_frame().turned);
  const TermEnergy after = term.energy(state);
  EXPECT_GT(std::fabs(after.stored - before.stored), 1e-6 * std::fabs(before.stored));
  // The jump (the frame moved too, by round-off only: the same footprint) booked exactly as work.
  EXPECT_NEAR(after.external_work - before.external_work, after.stored - before.stored, 1e-12 * std::fabs(before.stored));
  // The forces now are those of a term polarised along the new direction with the same frame.
  TensionTerm<3> turned = term_for(state, polarised_params(turning.actin_turn_polarity));
  ActinFrame<3> same = term.actin_frame();
  same.turned = false;
  turned.set_actin_frame(same);
  BodyForces<3> forces_turning = zero_forces(state);
  BodyForces<3> forces_reference = zero_forces(state);
  term.add_forces(state, forces_turning);
  turned.add_forces(state, forces_reference);
  for (std::size_t b = 0; b < 2; ++b) {
    for (std::size_t i = 0; i < forces_turning[b].size(); ++i) EXPECT_EQ(forces_turning[b][i], forces_reference[b][i]);
  }
  // Later updates keep the turn; a checkpoint's state restores it.
  state.time = 4e-6;
  term.advance(state, 1e-9);
  EXPECT_TRUE(term.actin_frame().turned);
  TensionTerm<3> resumed = term_for(state, turning);
  resumed.restore_internal_state(term.internal_state());
  EXPECT_TRUE(resumed.actin_frame().turned);
}

TEST(TensionTerm, PolarisedActinNetForceIsTheLineIntegralOfItsTension) {
  expect_net_actin_force_is_the_line_integral<2>(0.0);
  expect_net_actin_force_is_the_line_integral<2>(std::acos(-1.0));
  expect_net_actin_force_is_the_line_integral<3>(0.7);
  expect_net_actin_force_is_the_line_integral<3>(2.5);
}

TEST(TensionTerm, PolarisedActinForcesAreMinusEnergyGradient3D) {
  check_gradient<3>(4, 2, 23, polarised_params(0.7));
  check_gradient<3>(3, 2, 24, polarised_params(-2.1));
}

// The revolved surfaces (SurfaceGeometry::revolved): the frustum area vectors 2 pi r_q a_q,
// the covered disc and the actin ring, each force against the revolved energy. The axis nodes'
// radial components are left out: they are held (r = 0), and a move to r < 0 leaves the
// half-plane.
TEST(TensionTerm, ForcesAreMinusEnergyGradientRevolved) {
  for (const unsigned seed : {31u, 32u}) {
    SystemState<2> state = resting_cell_meridian(seed == 31u ? 8 : 6, seed == 31u ? 2 : 3, 0.05 * micron, seed);
    TensionTerm<2> term(0, state.bodies[0].reference.face_sets.at("outer"), 1,
                        state.bodies[1].reference.face_sets.at("top"), test_params(), 1000.0, 0.0,
                        SurfaceGeometry::revolved);
    const auto census = contact_census(term, state);
    EXPECT_GT(census[0], 0) << "no face in contact";
    EXPECT_GT(census[1], 0) << "no face in the transition band";
    EXPECT_GT(census[2], 0) << "no free face";
    for (const double time : {0.0, 2e-6}) {  // actin off, then on
      state.time = time;
      const double worst = expect_forces_match_energy<2>(
          term, state, [&](std::size_t b, std::size_t i, int d) { return d == 0 && state.bodies[b].x[i][0] == 0.0; });
      std::printf("  revolved tension, seed %u, t = %.0e s: max |F - F_fd| / max |F| = %.2e\n", seed, time, worst);
    }
    // Switching actin on lowers E by gamma_actin times the covered disc (dE/dgamma_line).
    state.time = 0.0;
    const double before = term.energy(state).stored;
    state.time = 2e-6;
    EXPECT_NEAR(term.energy(state).stored - before, -test_params().gamma_actin * term.covered_area(state), 1e-10 * before);
  }
}

TEST(TensionTerm, ForcesAreMinusEnergyGradientQuadratureOrders) {
  for (const int order : {1, 3}) {
    TensionParams params = test_params();
    params.quadrature_order = order;
    SystemState<2> state2 = resting_cell<2>(8, 2, 0.05 * micron, 31, true);
    TensionTerm<2> term2 = term_for(state2, params);
    expect_forces_match_energy(term2, state2);
    SystemState<3> state3 = resting_cell<3>(4, 2, 0.05 * micron, 32, true);
    TensionTerm<3> term3 = term_for(state3, params);
    expect_forces_match_energy(term3, state3);
  }
}

template <int dim>
void check_translation_invariance(bool with_substrate, const TensionParams& params = test_params()) {
  SystemState<dim> state = resting_cell<dim>(6, 2, 0.1 * micron, 41, with_substrate);
  state.time = 2e-6;  // actin on
  TensionTerm<dim> term = term_for(state, params);
  term.set_actin_frame(test_frame<dim>());
  BodyForces<dim> forces = zero_forces(state);
  term.add_forces(state, forces);
  Vec<dim> total = Vec<dim>::Zero();
  double scale = 0.0;
  for (const auto& body_forces : forces) {
    for (const Vec<dim>& f : body_forces) {
      total += f;
      scale = std::max(scale, f.norm());
    }
  }
  // E is invariant under a rigid translation of everything (the gap and every area are), so
  // the forces sum to zero up to round-off: ~1e-16 per term times a few hundred terms.
  EXPECT_LT(total.norm(), 1e-12 * scale) << "total " << total.transpose() << " scale " << scale;
}

TEST(TensionTerm, FreeDropForcesSumToZero) {
  check_translation_invariance<2>(false);
  check_translation_invariance<3>(false);
}

TEST(TensionTerm, CellAndSubstrateForcesSumToZero) {
  check_translation_invariance<2>(true);
  check_translation_invariance<3>(true);
  // The polarised actin lives on the substrate's material: its pull on the cell has its reaction
  // on the substrate (momentum), though its net force on the cell is not zero (below).
  check_translation_invariance<2>(true, polarised_params(0.0));
  check_translation_invariance<3>(true, polarised_params(0.7));
}

TEST(TensionTerm, FreeDropFeelsOnlyGammaCm) {
  SystemState<3> state = resting_cell<3>(4, 2, 0.05 * micron, 51, false);
  TensionTerm<3> term = term_for(state, test_params());
  for (const double w : term.contact_weights(state)) EXPECT_EQ(w, 0.0);
  EXPECT_TRUE(std::isinf(term.gap(state, Vec<3>::Zero())));
  state.time = 2e-6;
  expect_forces_match_energy(term, state);
}

template <int dim>
void check_box_energy() {
  const double side = 3.0 * micron;
  Mesh<dim> box = make_box<dim>(Vec<dim>::Constant(1.0 * micron), Vec<dim>::Constant(1.0 * micron + side),
                                [] {
                                  std::array<int, dim> cells;
                                  cells.fill(3);
                                  return cells;
                                }());
  std::vector<typename Mesh<dim>::Face> outer;
  for (const auto& [name, faces] : box.face_sets) outer.insert(outer.end(), faces.begin(), faces.end());
  box.face_sets["outer"] = outer;
  SystemState<dim> state;
  state.bodies.push_back(body_at_rest<dim>("cell", box, 1.0));
  const TensionParams params = test_params();
  TensionTerm<dim> term = term_for(state, params);
  const double area = dim == 2 ? 4.0 * side : 6.0 * side * side;  // perimeter / surface area
  // Straight edges and flat faces: the Gauss rule is exact, only round-off remains.
  EXPECT_NEAR(term.energy(state).stored, params.gamma_cm * area, 1e-14 * params.gamma_cm * area);
  EXPECT_EQ(term.energy(state).dissipation_rate, 0.0);
  // Capillary step: every outer edge is side / 3.
  const double h = side / 3.0;
  const auto limits = term.step_limits(state);
  ASSERT_EQ(limits.size(), 1u);
  EXPECT_EQ(limits[0].mechanism, "capillary_wave");
  const double gamma_max = params.gamma_ms + params.gamma_actin;  // 0.113 > gamma_cm
  EXPECT_NEAR(limits[0].dt, std::sqrt(1000.0 * h * h * h / (2.0 * std::numbers::pi * gamma_max)),
              1e-12 * limits[0].dt);
}

TEST(TensionTerm, BoxEnergyIsGammaCmTimesArea) {
  check_box_energy<2>();
  check_box_energy<3>();
}

/// A straight 2D contact line: the contact face A -> R lies on the substrate (gap 0 <= g_c:
/// w = 1, w' = 0) and the free face R -> Q leaves R at the angle theta inside the cell, long
/// enough that its quadrature points are above the band (w = 0). The horizontal force on R is
/// then exactly Eq. 3's imbalance gamma_ms + gamma_actin - gamma_cs - gamma_cm cos theta and
/// the vertical one gamma_cm sin theta (Sec. 2.1).
struct ContactLine {
  SystemState<2> state;
  std::vector<Mesh<2>::Face> cell_faces{{0, 1}, {1, 2}};
  std::vector<Mesh<2>::Face> top_faces;
};

ContactLine contact_line(double theta) {
  ContactLine line;
  BodyState<2> cell;
  cell.name = "cell";
  const double free_length = 2.0 * micron;
  cell.x = {Vec<2>(-1.0 * micron, 0.0), Vec<2>(1.0 * micron, 0.0),
            Vec<2>(1.0 * micron - free_length * std::cos(theta), free_length * std::sin(theta))};
  BodyState<2> substrate;
  substrate.name = "substrate";
  for (int i = 0; i <= 8; ++i) substrate.x.emplace_back((i - 4) * micron, 0.0);
  // Upward normal (t_y, -t_x) = (0, 1) needs t = -e_x: each top segment runs right to left.
  for (int i = 0; i < 8; ++i) line.top_faces.push_back({i + 1, i});
  line.state.bodies = {cell, substrate};
  return line;
}

TensionParams line_params() {
  TensionParams p = test_params();
  // Band 0.05 + 0.1 um: the contact face (gap 0) is inside w = 1, the free face's lowest Gauss
  // point is at 0.211 x 2 um x sin(theta) >= 0.21 um for 30 <= theta <= 150 deg, above it.
  p.contact_gap = 0.05 * micron;
  p.contact_transition = 0.1 * micron;
  return p;
}

TEST(TensionContactLine, HorizontalForceIsYoungImbalance) {
  const TensionParams params = line_params();
  for (const double degrees : {30.0, 60.0, 90.0, 120.0, 150.0}) {
    const double theta = degrees * std::numbers::pi / 180.0;
    for (const double time : {0.0, 2e-6}) {  // Eq. 1, then Eq. 3 with actin on
      ContactLine line = contact_line(theta);
      line.state.time = time;
      TensionTerm<2> term(0, line.cell_faces, 1, line.top_faces, params, 1000.0);
      const auto weights = term.contact_weights(line.state);
      ASSERT_EQ(weights[0], 1.0);
      ASSERT_EQ(weights[1], 0.0);
      EXPECT_NEAR(term.covered_area(line.state), 2.0 * micron, 1e-15 * micron);  // the contact face A -> R
      BodyForces<2> forces = zero_forces(line.state);
      term.add_forces(line.state, forces);
      const double gamma_line = params.gamma_ms + actin_tension<2>(params, ActinFrame<2>{}, Vec<2>::Zero(), time).value;
      const double expected_x = gamma_line - params.gamma_cs - params.gamma_cm * std::cos(theta);
      const Vec<2> f = forces[0][1];
      // Straight segments: exact up to round-off on sums of tensions of order 0.1 N/m.
      EXPECT_NEAR(f[0], expected_x, 1e-14) << degrees << " deg, t = " << time;
      EXPECT_NEAR(f[1], params.gamma_cm * std::sin(theta), 1e-14) << degrees << " deg";
      // Advancing the line by dx changes E by (gamma_cs - gamma_ms - gamma_actin + gamma_cm cos theta) dx.
      // eps = 1e-6 of the 1 um faces: truncation ~1e-12, round-off 1e-16 E / eps ~ 1e-9 N/m.
      const double eps = 1e-6 * micron;
      SystemState<2> moved = line.state;
      moved.bodies[0].x[1][0] += eps;
      const double plus = term.energy(moved).stored;
      moved.bodies[0].x[1][0] -= 2.0 * eps;
      const double minus = term.energy(moved).stored;
      EXPECT_NEAR((plus - minus) / (2.0 * eps),
                  params.gamma_cs - gamma_line + params.gamma_cm * std::cos(theta), 1e-8);
    }
  }
}

TEST(TensionContactLine, YoungAngleIsEquilibrium) {
  // gamma_ms = gamma_cs + gamma_cm cos(theta_Y) (Eq. 1): no horizontal force at theta_Y; with
  // actin, Eq. 3's theta' with cos(theta') = (gamma_ms + gamma_actin - gamma_cs) / gamma_cm.
  TensionParams params = line_params();
  params.gamma_actin = 0.02;  // < gamma_cm (1 - cos 60) = 0.0364: a late-stage angle exists
  const double theta_young = std::numbers::pi / 3.0;
  params.gamma_ms = params.gamma_cs + params.gamma_cm * std::cos(theta_young);
  const double theta_actin = std::acos((params.gamma_ms + params.gamma_actin - params.gamma_cs) / params.gamma_cm);
  for (const auto& [theta, time] : {std::pair{theta_young, 0.0}, std::pair{theta_actin, 2e-6}}) {
    ContactLine line = contact_line(theta);
    line.state.time = time;
    TensionTerm<2> term(0, line.cell_faces, 1, line.top_faces, params, 1000.0);
    BodyForces<2> forces = zero_forces(line.state);
    term.add_forces(line.state, forces);
    EXPECT_NEAR(forces[0][1][0], 0.0, 1e-14);  // round-off on tensions of 0.1 N/m
  }
}

template <int dim>
void check_thread_independence(int core_cells) {
  SystemState<dim> state = resting_cell<dim>(core_cells, 2, 0.02 * micron, 61, true);
  state.time = 2e-6;
  TensionTerm<dim> term = term_for(state, test_params());
  ASSERT_GT(term.cell_faces().size(), 256u) << "too few faces to fork a thread team";
  const int saved = omp_get_max_threads();
  std::vector<BodyForces<dim>> results;
  std::vector<double> energies;
  for (const int threads : {1, 2}) {
    omp_set_num_threads(threads);
    BodyForces<dim> forces = zero_forces(state);
    term.add_forces(state, forces);
    results.push_back(forces);
    energies.push_back(term.energy(state).stored);
  }
  omp_set_num_threads(saved);
  for (std::size_t b = 0; b < state.bodies.size(); ++b) {
    ASSERT_EQ(results[0][b].size(), results[1][b].size());
    EXPECT_EQ(std::memcmp(results[0][b].data(), results[1][b].data(), results[0][b].size() * sizeof(Vec<dim>)), 0)
        << "body " << b;
  }
  EXPECT_EQ(std::memcmp(&energies[0], &energies[1], sizeof(double)), 0);
}

TEST(TensionTerm, BitwiseEqualForOneAndTwoThreads) {
  check_thread_independence<2>(66);  // 264 outer segments
  check_thread_independence<3>(8);   // 384 outer quads
}

// The damped capillary step (time.damped_capillary_limit): half of the damped leapfrog bound
// (gamma + sqrt(gamma^2 + 4 omega^2)) / omega^2 of the wave k = (2 pi)^(1/3) / h, omega^2 =
// tension k^3 / rho, gamma = mu k^2 / rho; the undamped step bit for bit at mu = 0, and
// continuous there; about gamma / omega^2 = mu h / ((2 pi)^(1/3) tension) when overdamped.
TEST(CapillaryWaveStep, DampedStepMatchesItsLimits) {
  const double rho = 1000.0;
  const double h = 0.2 * micron;
  const double tension = 0.0728;
  const double undamped = std::sqrt(rho * h * h * h / (2.0 * std::numbers::pi * tension));
  EXPECT_EQ(capillary_wave_critical_step(rho, h, tension, 0.0), undamped);
  // mu -> 0: the root moves by gamma / (2 omega) relative, 1e-9 for mu = 1e-12 Pa s here.
  EXPECT_NEAR(capillary_wave_critical_step(rho, h, tension, 1e-12), undamped, 1e-9 * undamped);
  // Overdamped, mu = 10 Pa s (gamma / omega ~ 3e3): gamma / omega^2 to (omega / gamma)^2 ~ 1e-7.
  const double k = std::cbrt(2.0 * std::numbers::pi) / h;
  const double mu = 10.0;
  EXPECT_NEAR(capillary_wave_critical_step(rho, h, tension, mu), mu * h / (std::cbrt(2.0 * std::numbers::pi) * tension),
              1e-6 * mu * h / tension);
  // The paper's cell, mu = 0.01 Pa s: the closed form of the quadratic's root, to round-off.
  const double omega = std::sqrt(tension * k * k * k / rho);
  const double gamma = 0.01 / rho * k * k;
  const double expected = 0.5 * (gamma + std::sqrt(gamma * gamma + 4.0 * omega * omega)) / (omega * omega);
  EXPECT_NEAR(capillary_wave_critical_step(rho, h, tension, 0.01), expected, 1e-13 * expected);
  EXPECT_GT(expected / undamped, 3.0);  // 3-4x on the paper's cell (the header's claim)
  // The bound itself: the root z = -1 of (1 + g) z^2 - (2 + g - W^2) z + 1 at dt_crit.
  const double dt = damped_leapfrog_critical_step(omega, gamma);
  const double g = gamma * dt;
  const double W2 = omega * omega * dt * dt;
  EXPECT_NEAR((1.0 + g) + (2.0 + g - W2) + 1.0, 0.0, 1e-12 * W2);
  EXPECT_EQ(damped_leapfrog_critical_step(omega, 0.0), 2.0 / omega);
  EXPECT_TRUE(std::isinf(damped_leapfrog_critical_step(0.0, gamma)));
}

TEST(CapillaryWaveStep, TermReportsTheDampedStepWithImplicitViscosity) {
  const SystemState<3> state = resting_cell<3>(4, 2, 0.05 * micron, 51, false);
  const auto& outer = state.bodies[0].reference.face_sets.at("outer");
  const TensionParams params = test_params();
  const TensionTerm<3> undamped(0, outer, -1, {}, params, 1000.0);
  const TensionTerm<3> damped(0, outer, -1, {}, params, 1000.0, 0.01);
  const double plain = undamped.step_limits(state)[0].dt;
  const double gamma_max = std::max({params.gamma_cm, params.gamma_cs, params.gamma_ms + params.gamma_actin});
  // Recover the shortest edge from the undamped step, then the damped step of that edge.
  const double h = std::cbrt(plain * plain * 2.0 * std::numbers::pi * gamma_max / 1000.0);
  EXPECT_NEAR(damped.step_limits(state)[0].dt, capillary_wave_critical_step(1000.0, h, gamma_max, 0.01),
              1e-12 * plain);
  EXPECT_EQ(damped.step_limits(state)[0].mechanism, "capillary_wave");
  EXPECT_GT(damped.step_limits(state)[0].dt, plain);
}

TEST(TensionTerm, RejectsBadInput) {
  const SystemState<2> state = resting_cell<2>(4, 1, 0.0, 1, true);
  const auto& outer = state.bodies[0].reference.face_sets.at("outer");
  const auto& top = state.bodies[1].reference.face_sets.at("top");
  TensionParams bad = test_params();
  bad.gamma_cs = 0.0;  // a contact face without tension would crumple
  EXPECT_THROW(TensionTerm<2>(0, outer, 1, top, bad, 1000.0), std::invalid_argument);
  bad = test_params();
  bad.contact_transition = 0.0;
  EXPECT_THROW(TensionTerm<2>(0, outer, 1, top, bad, 1000.0), std::invalid_argument);
  bad = test_params();
  bad.quadrature_order = 5;
  EXPECT_THROW(TensionTerm<2>(0, outer, 1, top, bad, 1000.0), std::invalid_argument);
  EXPECT_THROW(TensionTerm<2>(0, outer, -1, top, test_params(), 1000.0), std::invalid_argument);
  EXPECT_THROW(TensionTerm<2>(0, outer, 1, {}, test_params(), 1000.0), std::invalid_argument);
  EXPECT_THROW(TensionTerm<2>(0, outer, 1, top, test_params(), 0.0), std::invalid_argument);
  EXPECT_THROW(TensionTerm<2>(0, outer, 1, top, test_params(), 1000.0, -0.01), std::invalid_argument);
  EXPECT_THROW(TensionTerm<2>(0, outer, 1, top, test_params(), 1000.0, std::nan("")), std::invalid_argument);
  TensionTerm<2> wrong_body(2, outer, 1, top, test_params(), 1000.0);
  EXPECT_THROW(wrong_body.energy(state), std::invalid_argument);
}


TEST(SubstrateTensionStep, StringOfTheTopIsItsExactBoundAndAddsToTheElasticLimit) {
  // The top of contact_line's substrate, 8 segments of h = 1 um, every node of mass m: gamma_ms
  // |a| makes it a string, whose free-free modes are lambda_k = (2 gamma / (h m)) (1 - cos(k pi /
  // 9)), k = 0..8. The term's Gershgorin bound 4 gamma / (h m) (an interior node's row) is
  // their supremum: dt = sqrt(h m / gamma) to round-off, below the exact 2 / sqrt(lambda_8) by
  // the factor sqrt((1 - cos(8 pi / 9)) / 2) = 0.985.
  ContactLine line = contact_line(std::numbers::pi / 2.0);
  const double mass = 1e-12;  // kg per metre of depth
  line.state.bodies[1].mass.assign(line.state.bodies[1].x.size(), mass);
  const TensionParams params = line_params();
  TensionTerm<2> term(0, line.cell_faces, 1, line.top_faces, params, 1000.0);
  const std::vector<StepLimit> limits = term.step_limits(line.state);
  ASSERT_EQ(limits.size(), 2u);
  const StepLimit& top = limits[1];
  EXPECT_EQ(top.mechanism, "substrate_surface_tension");
  EXPECT_EQ(top.body, 1);
  EXPECT_TRUE(top.additive);
  const double h = 1.0 * micron;
  EXPECT_NEAR(top.dt, std::sqrt(h * mass / params.gamma_ms), 1e-12 * top.dt);
  const double exact = 2.0 / std::sqrt(2.0 * params.gamma_ms / (h * mass) * (1.0 - std::cos(8.0 * std::numbers::pi / 9.0)));
  EXPECT_LT(top.dt, exact);
  EXPECT_NEAR(top.dt / exact, std::sqrt((1.0 - std::cos(8.0 * std::numbers::pi / 9.0)) / 2.0), 1e-12);
  // With the substrate's elastic limit on the same body the two count as one, 1 / sqrt(1 / a^2 +
  // 1 / b^2); another body's limit and a non-additive one stay apart.
  const StepLimit elastic{"substrate_shear", 1.5 * top.dt, 1, 7, "", true};
  const StepLimit capillary{"capillary_wave", 10.0 * top.dt, 0, -1, "", false};
  const StepLimit binding = binding_limit({capillary, top, elastic});
  EXPECT_EQ(binding.mechanism, "substrate_surface_tension+substrate_shear");
  EXPECT_NEAR(binding.dt, 1.0 / std::sqrt(1.0 / (top.dt * top.dt) + 1.0 / (elastic.dt * elastic.dt)), 1e-15 * top.dt);
  EXPECT_EQ(binding.body, 1);
  const StepLimit alone = binding_limit({capillary, elastic});
  EXPECT_EQ(alone.mechanism, "substrate_shear");
  EXPECT_EQ(alone.dt, elastic.dt);
  const StepLimit small_capillary{"capillary_wave", 0.1 * top.dt, 0, -1, "", false};
  EXPECT_EQ(binding_limit({small_capillary, top, elastic}).mechanism, "capillary_wave");
  // No gamma_ms: no limit of the top.
  TensionParams no_tension = params;
  no_tension.gamma_ms = 0.0;
  EXPECT_EQ(TensionTerm<2>(0, line.cell_faces, 1, line.top_faces, no_tension, 1000.0).step_limits(line.state).size(), 1u);
}

}  // namespace
}  // namespace cellspread
