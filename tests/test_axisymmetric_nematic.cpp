// The director of the axisymmetric twin (cell/axisymmetric_nematic_term.hpp): the discrete free
// energy's gradient against central differences near the axis, the hoop Laplacian of fields
// without curvature, the stress patch test with the hoop divergence, invariance under an axial
// translation, the vanishing order parameter and the azimuthal dipole of a radial director (at
// t = 0 and along a run with the cell fluid), the hoop rate in tr(l), the free-surface anchoring,
// the rezone's remap, the diffusion limit against the assembled operator, substeps, the implicit
// diffusion and the checkpoint round trip.

#include "helpers/measurement.hpp"
#include "cell/axisymmetric_fluid_term.hpp"
#include "cell/axisymmetric_nematic_term.hpp"
#include "helpers/bodies.hpp"
#include "mesh/box.hpp"
#include "mesh/generators.hpp"
#include "mesh/quality.hpp"
#include "solver/leapfrog_integrator.hpp"

#include <Eigen/Dense>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <random>
#include <string>
#include <vector>

namespace cellspread {
namespace {

using fixtures::record_measurement;

constexpr double micron = 1e-6;
constexpr double kRadius = 5.0 * micron;


/// The meridian of the paper's ball: make_ball<2> (core n even) cut at x = 0.
Mesh<2> half_ball(int core_cells, int shell_layers) {
  return meridional_half(make_ball<2>({kRadius, core_cells, shell_layers, 0.4, 1.0}, Vec<2>::Zero()));
}

bool on_axis(const Mesh<2>& mesh, int node) { return mesh.nodes[node][0] == 0.0; }

/// Nodes off the outer boundary (the axis nodes between the poles included).
std::vector<char> interior_nodes(const Mesh<2>& mesh) {
  std::vector<char> interior(mesh.nodes.size(), 1);
  for (const int node : mesh.node_sets.at("outer")) interior[node] = 0;
  return interior;
}

/// `base` moved at random by up to `amplitude` per component; the axis nodes keep r = 0.
std::vector<Vec<2>> jittered_keeping_axis(const std::vector<Vec<2>>& base, double amplitude, unsigned seed) {
  std::mt19937 random(seed);
  std::uniform_real_distribution<double> jitter(-amplitude, amplitude);
  std::vector<Vec<2>> x = base;
  for (Vec<2>& point : x) {
    const double dr = jitter(random), dz = jitter(random);
    if (point[0] != 0.0) point[0] += dr;
    point[1] += dz;
  }
  return x;
}

std::vector<Vec<2>> jittered_field(const std::vector<Vec<2>>& base, double amplitude, unsigned seed) {
  std::mt19937 random(seed);
  std::uniform_real_distribution<double> jitter(-amplitude, amplitude);
  std::vector<Vec<2>> h = base;
  for (Vec<2>& value : h) value += Vec<2>(jitter(random), jitter(random));
  return h;
}

double largest_norm(const std::vector<Vec<2>>& values) {
  double largest = 0.0;
  for (const Vec<2>& v : values) largest = std::max(largest, v.norm());
  return largest;
}

// F = 1/2 h^T K h + sum M_a R(h_a) with the hoop block, on a jittered meridian, and its gradient
// (K h)_a + M_a r(h_a): central differences with a step 1e-6 of |h| ~ 1 (truncation 1e-12,
// round-off eps F / 1e-6 ~ 1e-10 relative): 1e-6 of the gradient's scale, at every node within
// 1.5 um of the axis (the axis nodes' both components: the quadrature's energy is defined for any
// h) and every third node elsewhere.
TEST(AxisymmetricNematic, ForcesAreMinusEnergyGradientForTheDirectorFreeEnergy) {
  const Mesh<2> mesh = half_ball(4, 2);
  NematicParams c;
  c.epsilon = 2.0 * micron;  // the Landau part comparable to the Frank part
  const auto x = jittered_keeping_axis(mesh.nodes, 0.1 * micron, 1u);
  const auto h = jittered_field(NematicTerm<2>::radial_director(mesh.nodes, Vec<2>(0.0, 0.3 * micron)), 0.3, 2u);
  AxisymmetricNematicTerm term(0, mesh, {}, c, h);
  const auto gradient = term.director_free_energy_gradient(x, h);
  const double scale = largest_norm(gradient);
  const double step = 1e-6;
  double worst = 0.0;
  int checked = 0;
  for (int node = 0; node < mesh.node_count(); ++node) {
    if (!(mesh.nodes[node][0] < 1.5 * micron) && node % 3 != 0) continue;
    for (int d = 0; d < 2; ++d) {
      auto plus = h, minus = h;
      plus[node][d] += step;
      minus[node][d] -= step;
      const double difference =
          (term.director_free_energy(x, plus) - term.director_free_energy(x, minus)) / (2.0 * step);
      worst = std::max(worst, std::fabs(difference - gradient[node][d]) / scale);
      EXPECT_NEAR(difference, gradient[node][d], 1e-6 * scale) << "node " << node << " component " << d;
      ++checked;
    }
  }
  EXPECT_GT(checked, 20);
  record_measurement("worst_relative_error", worst);
}

// The hoop Laplacian: h = (a r, 0) has (lap h)_r = lap(a r) - a r / r^2 = a / r - a / r = 0, and
// h = (0, b z) has lap h = 0. The discrete lap at interior nodes vanishes for both to round-off on
// ANY mesh (the header comment's argument: the Gauss rule integrates r dN_a/dr det J and
// N_a (a r / r) det J exactly, and they sum to int d(r N_a)/dr dA = 0), so the observed "order"
// on two meshes is that of round-off: checked on the meridian of 4 x 2 and 8 x 4 cells, jittered,
// relative to a / l (the size of each of the terms that cancel, l the smallest element).
// A field with curvature, h = (r^3 / R^3, (r^2 + z^2) / R^2) (lap h = (8 r / R, 6) / R^2), shows the lumped
// Laplacian's own pointwise error at the interior nodes (recorded, not asserted: 0.27 and 0.24 of
// |lap h| on the two meshes, O(1) at the inner square's corner, as the plane term's own there).
TEST(AxisymmetricNematic, HoopLaplacianVanishesForFieldsWithoutCurvature) {
  const NematicParams c;
  const double a = 1.0 / kRadius;  // 1/m: h_r = r / R
  double previous_curved_error = 0.0;
  for (const int refinement : {1, 2}) {
    const Mesh<2> mesh = half_ball(4 * refinement, 2 * refinement);
    const double smallest = mesh_quality<2>(mesh).min_characteristic_length;
    const auto x = jittered_keeping_axis(mesh.nodes, 0.05 * smallest, 3u);
    const std::vector<char> interior = interior_nodes(mesh);
    AxisymmetricNematicTerm term(0, mesh, {}, c, std::vector<Vec<2>>(mesh.nodes.size(), Vec<2>::UnitY()));
    std::vector<Vec<2>> radial(x.size()), axial(x.size()), curved(x.size());
    for (std::size_t n = 0; n < x.size(); ++n) {
      radial[n] = Vec<2>(a * x[n][0], 0.0);
      axial[n] = Vec<2>(0.0, a * x[n][1]);
      curved[n] = Vec<2>(std::pow(x[n][0] / kRadius, 3), (x[n][0] * x[n][0] + x[n][1] * x[n][1]) / (kRadius * kRadius));
    }
    // The Frank energies: |grad h|^2 = a^2 + (a r / r)^2 = 2 a^2 and a^2, so 1/2 h^T K h = a^2 V and
    // a^2 V / 2 (V the revolved volume, sum_a M_a; the rule integrates both exactly; epsilon so large
    // that the Landau part is 1e-30 of them).
    {
      NematicParams no_landau = c;
      no_landau.epsilon = 1e10;
      AxisymmetricNematicTerm frank(0, mesh, {}, no_landau, std::vector<Vec<2>>(mesh.nodes.size(), Vec<2>::UnitY()));
      double volume = 0.0;
      for (const double m : frank.lumped_masses(x)) volume += m;
      EXPECT_NEAR(frank.director_free_energy(x, radial), a * a * volume, 1e-12 * a * a * volume);
      EXPECT_NEAR(frank.director_free_energy(x, axial), 0.5 * a * a * volume, 1e-12 * a * a * volume);
    }
    const auto lap_radial = term.nodal_laplacian(x, radial);
    const auto lap_axial = term.nodal_laplacian(x, axial);
    const auto lap_curved = term.nodal_laplacian(x, curved);
    double worst_radial = 0.0, worst_axial = 0.0, worst_curved = 0.0;
    for (int n = 0; n < mesh.node_count(); ++n) {
      if (!interior[n]) continue;
      if (!on_axis(mesh, n)) worst_radial = std::max(worst_radial, lap_radial[n].norm());
      worst_axial = std::max(worst_axial, lap_axial[n].norm());
      if (!on_axis(mesh, n)) {
        const Vec<2> exact = Vec<2>(8.0 * x[n][0] / kRadius, 6.0) / (kRadius * kRadius);
        worst_curved = std::max(worst_curved, (lap_curved[n] - exact).norm() * kRadius * kRadius / 6.0);
      }
    }
    const double scale = a / smallest;
    EXPECT_LE(worst_radial, 1e-10 * scale) << refinement;
    EXPECT_LE(worst_axial, 1e-10 * scale) << refinement;
    record_measurement("radial_relative_" + std::to_string(refinement), worst_radial / scale);
    record_measurement("axial_relative_" + std::to_string(refinement), worst_axial / scale);
    record_measurement("curved_relative_" + std::to_string(refinement), worst_curved);
    if (refinement == 2) record_measurement("curved_order", std::log2(previous_curved_error / worst_curved));
    previous_curved_error = worst_curved;
  }
}

/// A_a = int N_a dA, the meridional area shares of the nodes at positions x.
std::vector<double> meridional_area_shares(const Mesh<2>& mesh, const std::vector<Vec<2>>& x) {
  std::vector<double> shares(x.size(), 0.0);
  for (const auto& element : mesh.elements) {
    Q1<2>::NodalVectors corners;
    for (int a = 0; a < 4; ++a) corners.col(a) = x[element[a]];
    for (int q = 0; q < Q1<2>::gauss_point_count; ++q) {
      const Q1<2>::Point xi = Q1<2>::gauss_point(q);
      const double det = Q1<2>::jacobian(corners, Q1<2>::reference_gradients(xi)).determinant();
      const Q1<2>::NodalValues shape = Q1<2>::shape_functions(xi);
      for (int a = 0; a < 4; ++a) shares[element[a]] += det * Q1<2>::gauss_weight * shape[a];
    }
  }
  return shares;
}

// Patch test of f_a = -int sigma : grad(N_a e_i) dV. (a) The one uniform director field an
// axisymmetric body without swirl can hold is h = (0, h_z): uniform cylindrical components
// (h_r, h_z) with h_r != 0 are not a uniform vector (e_r turns). With s = (0, s_z) uniform too,
// sigma = (lambda h_z s_z - xi h_z^2) e_z e_z is a uniform equilibrium stress: the interior forces
// vanish to round-off (1e-10 of the largest nodal force). (b) Uniform cylindrical components of a
// general (h, s) give a uniform-component sigma whose divergence is (div sigma)_r =
// (sigma_rr - sigma_thth) / r, (div sigma)_z = sigma_zr / r: the interior forces are exactly
// int N_a div(sigma) dV = 2 pi (sigma_rr - sigma_thth, sigma_zr) A_a, A_a = int N_a dA (the
// integrands are polynomials the Gauss rule integrates exactly), which checks the hoop stress,
// the asymmetric sigma_zr / sigma_rz placement and the axis nodes. (c) The axial forces sum to 0.
TEST(AxisymmetricNematic, PatchTestUniformStressAndTheHoopDivergence) {
  const Mesh<2> mesh = half_ball(6, 3);
  const auto x = jittered_keeping_axis(mesh.nodes, 0.08 * micron, 4u);
  NematicParams c;
  c.xi = 3.0e2;  // Pa: every part of the stress of the same size
  AxisymmetricNematicTerm term(0, mesh, mesh.face_sets.at("outer"), c,
                               AxisymmetricNematicTerm::radial_director(mesh.nodes, Vec<2>::Zero()));
  const std::vector<char> interior = interior_nodes(mesh);
  std::vector<Vec<2>> f(x.size());
  {
    const std::vector<Vec<2>> h(x.size(), Vec<2>(0.0, 0.8)), s(x.size(), Vec<2>(0.0, 4.0e2));
    term.nematic_forces(x, h, s, f);
    const double scale = largest_norm(f);
    ASSERT_GT(scale, 0.0);
    double worst = 0.0;
    for (int n = 0; n < mesh.node_count(); ++n) {
      if (interior[n]) worst = std::max(worst, f[n].norm() / scale);
    }
    EXPECT_LE(worst, 1e-10);
    record_measurement("uniform_axial_interior_relative", worst);
  }
  {
    const Vec<2> h_uniform(0.6, 0.8), s_uniform(2.0e2, -1.0e2);
    const std::vector<Vec<2>> h(x.size(), h_uniform), s(x.size(), s_uniform);
    term.nematic_forces(x, h, s, f);
    const AxisymmetricTensor sigma = axisymmetric_nematic_stress(h_uniform, s_uniform, c);
    EXPECT_EQ(sigma(2, 2), 0.0);
    EXPECT_NE(sigma(0, 1), sigma(1, 0));  // asymmetric: the check below tells them apart
    const std::vector<double> shares = meridional_area_shares(mesh, x);
    const double scale = largest_norm(f);
    double worst = 0.0, axial_sum = 0.0;
    for (int n = 0; n < mesh.node_count(); ++n) {
      axial_sum += f[n][1];
      if (!interior[n]) continue;
      const Vec<2> expected = 2.0 * std::numbers::pi * shares[n] * Vec<2>(sigma(0, 0) - sigma(2, 2), sigma(1, 0));
      worst = std::max(worst, (f[n] - expected).norm() / scale);
    }
    EXPECT_LE(worst, 1e-10);
    EXPECT_LE(std::fabs(axial_sum), 1e-12 * scale * mesh.node_count());
    record_measurement("hoop_divergence_interior_relative", worst);
  }
}

SystemState<2> cell_state(const Mesh<2>& mesh) {
  SystemState<2> state;
  state.bodies.push_back(fixtures::body_at_rest<2>("cell", mesh, 1.0));
  for (int n = 0; n < mesh.node_count(); ++n) {
    if (on_axis(mesh, n)) state.bodies[0].fixed[n] |= 1u;
  }
  return state;
}

// A rigid translation along z (v = (0, U), x shifted by U t) is no deformation: l = 0 up to
// round-off, the operators and normals are those of the shifted mesh. (a) The uniform axial
// director h = (0, 1) then stays itself (|h| = 1: r(h) = 0; K of a constant: 0 to round-off).
// (b) A radial director held on the surface evolves (diffusion, Landau) exactly as on the mesh at
// rest, 1e-12 relative over five steps with the forces in between (the shift costs the last
// digits of x: 10 um in 5 um positions).
TEST(AxisymmetricNematic, RigidTranslationAlongTheAxisLeavesTheDirectorUnchanged) {
  const Mesh<2> mesh = half_ball(4, 2);
  const NematicParams c;
  const double speed = 2.0, dt = 1e-10, shift = 10.0 * micron;
  {
    AxisymmetricNematicTerm term(0, mesh, {}, c, std::vector<Vec<2>>(mesh.nodes.size(), Vec<2>::UnitY()));
    SystemState<2> state = cell_state(mesh);
    for (int n = 0; n < mesh.node_count(); ++n) {
      state.bodies[0].v[n] = Vec<2>(0.0, speed);
      state.bodies[0].x[n] = mesh.nodes[n] + Vec<2>(0.0, speed * dt);
    }
    term.advance(state, dt);
    double worst = 0.0;
    for (const Vec<2>& h : term.director()) worst = std::max(worst, (h - Vec<2>::UnitY()).norm());
    EXPECT_LE(worst, 1e-12);
    record_measurement("uniform_change", worst);
  }
  const auto radial = AxisymmetricNematicTerm::radial_director(mesh.nodes, Vec<2>::Zero());
  AxisymmetricNematicTerm moving(0, mesh, mesh.face_sets.at("outer"), c, radial);
  AxisymmetricNematicTerm resting(0, mesh, mesh.face_sets.at("outer"), c, radial);
  SystemState<2> moved = cell_state(mesh), rest = cell_state(mesh);
  for (int n = 0; n < mesh.node_count(); ++n) {
    moved.bodies[0].x[n] += Vec<2>(0.0, shift);
    moved.bodies[0].v[n] = Vec<2>(0.0, speed);
  }
  BodyForces<2> forces_moved = fixtures::zero_forces(moved), forces_rest = fixtures::zero_forces(rest);
  moving.add_forces(moved, forces_moved);
  resting.add_forces(rest, forces_rest);
  for (int step = 0; step < 5; ++step) {
    for (Vec<2>& x : moved.bodies[0].x) x[1] += speed * dt;
    moving.advance(moved, dt);
    resting.advance(rest, dt);
    moving.add_forces(moved, forces_moved);
    resting.add_forces(rest, forces_rest);
  }
  double worst = 0.0;
  for (int n = 0; n < mesh.node_count(); ++n) {
    worst = std::max(worst, (moving.director()[n] - resting.director()[n]).norm());
  }
  EXPECT_LE(worst, 1e-12);
  EXPECT_NE(resting.director(), radial);  // the field did evolve
  record_measurement("radial_difference", worst);
}

/// Checks the order parameter, the dipole's direction and the axis condition of a term at a state.
void expect_azimuthal_and_orderless(AxisymmetricNematicTerm& term, const SystemState<2>& state, double* largest_p) {
  for (const NematicAxis axis : {NematicAxis::initial, NematicAxis::current}) {
    const NematicElementFields<2> fields = term.element_fields(state, axis);
    for (int e = 0; e < term.element_count(); ++e) {
      ASSERT_LE(std::fabs(fields.orientation_order[e]), 1e-10) << "element " << e;
      *largest_p = std::max(*largest_p, std::fabs(fields.polarization[e][0]));
    }
  }
  // m = e_ijk sigma_jk e_i in (e_r, e_theta, e_z): its r and z components are sigma_thetaz -
  // sigma_ztheta and sigma_rtheta - sigma_thetar, which vanish: the dipole is azimuthal.
  for (const AxisymmetricTensor& sigma : term.element_stresses(state)) {
    ASSERT_EQ(sigma(2, 1) - sigma(1, 2), 0.0);
    ASSERT_EQ(sigma(0, 2) - sigma(2, 0), 0.0);
  }
  for (const int node : term.axis_nodes()) ASSERT_EQ(term.director()[node][0], 0.0) << "axis node " << node;
}

// Eq. 46 in the twin: a radial director on the meridian of a sphere (its centre on the axis),
// held to the normals of the outer surface. p is azimuthal and n meridional, so cos theta-bar
// = (p / |p|) . n = 0 at every element, computed, not set (1e-10: round-off of a dot product that
// is exactly 0 here); the dipole has no r or z component; the axis nodes keep h_r = 0 exactly
// and the poles hold n = (0, +-1). The same after 300 steps of a run with the cell fluid, the
// axis held radially, where p has grown from 0 (the flow that the nematic stress drives).
TEST(AxisymmetricNematic, RadialDirectorOnASphereHasNoOrderParameterAndAnAzimuthalDipole) {
  const Mesh<2> mesh = half_ball(4, 3);
  const NematicParams c;
  EXPECT_THROW(AxisymmetricNematicTerm::radial_director(mesh.nodes, Vec<2>(1e-7, 0.0)), std::invalid_argument);
  SystemState<2> state = cell_state(mesh);
  ForceTerms<2> terms;
  auto fluid = std::make_unique<AxisymmetricCellFluidTerm>(0, mesh, CellFluid{2.2e8, 1.0e-2}, 1.0e3);
  state.bodies[0].mass = fluid->lumped_masses();
  auto nematic = std::make_unique<AxisymmetricNematicTerm>(
      0, mesh, mesh.face_sets.at("outer"), c, AxisymmetricNematicTerm::radial_director(mesh.nodes, Vec<2>::Zero()));
  AxisymmetricNematicTerm& term = *nematic;
  EXPECT_EQ(term.name(), "nematic_axisymmetric");
  terms.push_back(std::move(fluid));
  terms.push_back(std::move(nematic));
  const std::vector<Vec<2>> normals = term.anchored_normals(state.bodies[0].x);
  int poles = 0;
  for (std::size_t i = 0; i < term.anchored_nodes().size(); ++i) {
    if (!term.is_on_axis(term.anchored_nodes()[i])) continue;
    ++poles;
    EXPECT_EQ(normals[i][0], 0.0);
    EXPECT_EQ(normals[i][1], mesh.nodes[term.anchored_nodes()[i]][1] > 0.0 ? 1.0 : -1.0);  // outward
  }
  EXPECT_EQ(poles, 2);
  double initial_p = 0.0;
  expect_azimuthal_and_orderless(term, state, &initial_p);

  LeapfrogIntegrator<2> integrator(state, terms, IntegratorOptions{});
  integrator.initialize();
  for (int step = 0; step < 300; ++step) {
    integrator.step();
    for (const int node : term.axis_nodes()) ASSERT_EQ(term.director()[node][0], 0.0) << "step " << step;
  }
  double later_p = 0.0;
  expect_azimuthal_and_orderless(term, state, &later_p);
  EXPECT_GT(later_p, 10.0 * initial_p);
  EXPECT_GT(later_p, 0.0);
  record_measurement("initial_largest_p", initial_p);
  record_measurement("later_largest_p", later_p);
  record_measurement("simulated_time_s", state.time);
}

// The hoop entry of the velocity gradient: the radial flow v = (c r, 0) has l = diag(c, 0) in the
// meridian and l_thth = v_r / r = c, so tr(l) = 2 c (the meridional trace alone would say c). On
// the uniform axial director h = (0, 1) (lap h = 0, r(h) = 0 at |h| = 1, d h = 0, no spin) Eq. 26
// leaves Dh/Dt = -nu2 tr(l) h: one step gives h_z = 1 - dt nu2 2 c', c' = c / (1 + c dt / 2) the
// rate at the midpoint positions x^(n+1/2) = (1 + c dt / 2) X (where l is taken). 1e-9 of the
// change: round-off of K of a constant and of the midpoint gradient.
TEST(AxisymmetricNematic, HoopRateEntersTheTraceOfTheVelocityGradient) {
  const Mesh<2> mesh = half_ball(4, 2);
  const NematicParams c;
  AxisymmetricNematicTerm term(0, mesh, {}, c, std::vector<Vec<2>>(mesh.nodes.size(), Vec<2>::UnitY()));
  SystemState<2> state = cell_state(mesh);
  const double rate = 1.0e4, dt = 1.0e-9;  // 1/s, s
  for (int n = 0; n < mesh.node_count(); ++n) {
    state.bodies[0].v[n] = Vec<2>(rate * mesh.nodes[n][0], 0.0);
    state.bodies[0].x[n] = mesh.nodes[n] + dt * state.bodies[0].v[n];
  }
  term.advance(state, dt);
  const double midpoint_rate = rate / (1.0 + 0.5 * rate * dt);
  const double change = dt * c.nu2 * 2.0 * midpoint_rate;
  double worst = 0.0;
  for (const Vec<2>& h : term.director()) worst = std::max(worst, (h - Vec<2>(0.0, 1.0 - change)).norm());
  EXPECT_LE(worst, 1e-9 * change);
  record_measurement("error_over_change", worst / change);
}

// Anchoring on the free surface only (anchor_free_surface_only, NematicTerm's rule): the faces of
// the bottom cap (z < -0.8 R) reported in contact hold no normal, so the nodes whose faces are all
// in contact (the bottom pole among them) evolve by Eq. 26 with the natural condition, h_r = 0 on
// the axis still, while the rest of the surface stays on its normals.
TEST(AxisymmetricNematic, FreeSurfaceAnchoringReleasesTheContactFaces) {
  const Mesh<2> mesh = half_ball(4, 2);
  const NematicParams c;
  const std::vector<Mesh<2>::Face>& faces = mesh.face_sets.at("outer");
  AxisymmetricNematicTerm term(0, mesh, faces, c, AxisymmetricNematicTerm::radial_director(mesh.nodes, Vec<2>::Zero()));
  const auto in_contact = [&](const Mesh<2>::Face& face) {
    return mesh.nodes[face[0]][1] < -0.8 * kRadius && mesh.nodes[face[1]][1] < -0.8 * kRadius;
  };
  term.anchor_free_surface_only([&](const SystemState<2>&, std::span<double> weights) {
    for (std::size_t f = 0; f < faces.size(); ++f) weights[f] = in_contact(faces[f]) ? 1.0 : 0.0;
  });
  SystemState<2> state = cell_state(mesh);
  term.advance(state, 1e-10);
  int released = 0;
  for (const int node : term.anchored_nodes()) {
    bool has_free_face = false;
    for (const auto& face : faces) {
      if ((face[0] == node || face[1] == node) && !in_contact(face)) has_free_face = true;
    }
    EXPECT_EQ(term.is_anchored(node), has_free_face) << "node " << node;
    if (!has_free_face) ++released;
  }
  EXPECT_GE(released, 1);
  int bottom_pole = -1;
  for (const int node : term.axis_nodes()) {
    if (bottom_pole < 0 || mesh.nodes[node][1] < mesh.nodes[bottom_pole][1]) bottom_pole = node;
  }
  EXPECT_FALSE(term.is_anchored(bottom_pole));
  EXPECT_EQ(term.director()[bottom_pole][0], 0.0);
  EXPECT_NE(term.director()[bottom_pole][1], -1.0);  // evolved from its normal
  const auto normals = term.anchored_normals(state.bodies[0].x);
  for (std::size_t i = 0; i < normals.size(); ++i) {
    if (term.is_anchored(term.anchored_nodes()[i])) {
      EXPECT_EQ(term.director()[term.anchored_nodes()[i]], normals[i]);
    }
  }
}

// The rezone's remap carries a linear director exactly: h = (a r, b z + c) on a jittered meridian,
// the interior nodes moved (the axis nodes along z only), becomes the same field at the new places
// (1e-12 of |h|), h_r = 0 on the axis.
TEST(AxisymmetricNematic, RezoneRemapCarriesALinearDirectorExactly) {
  const Mesh<2> mesh = half_ball(4, 2);
  const NematicParams c;
  const auto field = [](const Vec<2>& x) { return Vec<2>(0.1 * x[0] / kRadius, 0.2 * x[1] / kRadius + 0.7); };
  const auto x_old = jittered_keeping_axis(mesh.nodes, 0.1 * micron, 10u);
  std::vector<Vec<2>> h(x_old.size());
  for (std::size_t n = 0; n < h.size(); ++n) h[n] = field(x_old[n]);
  AxisymmetricNematicTerm term(0, mesh, {}, c, h);
  term.set_director(h);
  std::vector<Vec<2>> x_new = jittered_keeping_axis(x_old, 0.05 * micron, 11u);
  const std::vector<char> interior = interior_nodes(mesh);
  for (std::size_t n = 0; n < x_new.size(); ++n) {
    if (!interior[n]) x_new[n] = x_old[n];  // the surface does not move in a rezone
  }
  remap_director_after_rezone(term, mesh, x_old, x_new);
  for (std::size_t n = 0; n < h.size(); ++n) {
    EXPECT_LE((term.director()[n] - field(x_new[n])).norm(), 1e-12) << "node " << n;
  }
  for (const int node : term.axis_nodes()) EXPECT_EQ(term.director()[node][0], 0.0);
}

// The director_diffusion limit is a bound: at most 2 / (gamma lambda_max) of the assembled M^-1 K
// on the unknowns (the axis nodes' h_r excluded), on the meridian jittered; the ratio recorded.
TEST(AxisymmetricNematic, DirectorDiffusionLimitBoundsTheAssembledOperator) {
  const Mesh<2> mesh = half_ball(4, 2);
  const NematicParams c;
  SystemState<2> state = cell_state(mesh);
  state.bodies[0].x = jittered_keeping_axis(mesh.nodes, 0.1 * micron, 6u);
  const auto& x = state.bodies[0].x;
  AxisymmetricNematicTerm term(0, mesh, {}, c, std::vector<Vec<2>>(mesh.nodes.size(), Vec<2>::UnitY()));
  const auto limits = term.step_limits(state);
  ASSERT_EQ(limits[0].mechanism, "director_diffusion");
  std::vector<int> unknowns;  // component index 2 n + d
  for (int n = 0; n < mesh.node_count(); ++n) {
    if (!on_axis(mesh, n)) unknowns.push_back(2 * n);
    unknowns.push_back(2 * n + 1);
  }
  const std::vector<double> masses = term.lumped_masses(x);
  const int size = static_cast<int>(unknowns.size());
  Eigen::MatrixXd scaled(size, size);  // M^1/2 (M^-1 K) M^-1/2, symmetric
  for (int j = 0; j < size; ++j) {
    std::vector<Vec<2>> unit(x.size(), Vec<2>::Zero());
    unit[unknowns[j] / 2][unknowns[j] % 2] = 1.0;
    const auto column = term.nodal_laplacian(x, unit);  // -M^-1 K e_j
    for (int i = 0; i < size; ++i) {
      scaled(i, j) = -column[unknowns[i] / 2][unknowns[i] % 2] * std::sqrt(masses[unknowns[i] / 2] / masses[unknowns[j] / 2]);
    }
  }
  const double symmetry = (scaled - scaled.transpose()).norm() / scaled.norm();
  EXPECT_LE(symmetry, 1e-12);
  const double lambda = Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(0.5 * (scaled + scaled.transpose()),
                                                                       Eigen::EigenvaluesOnly)
                            .eigenvalues()
                            .maxCoeff();
  const double exact = 2.0 / (c.gamma * lambda);
  EXPECT_LE(limits[0].dt, exact * (1.0 + 1e-12));
  EXPECT_GE(limits[0].dt, 0.2 * exact);  // not uselessly low
  record_measurement("limit_over_exact", limits[0].dt / exact);
}

// Substeps: with v = 0, one step of dt split into K substeps is K plain steps of dt / K bit for
// bit (the same element operators applied); at 3.2 times the director's own limit plain steps
// blow up while K = 4 substeps keep |h| bounded.
TEST(AxisymmetricNematic, SubstepsEqualPlainStepsAndStabiliseDiffusion) {
  const Mesh<2> mesh = half_ball(4, 2);
  const NematicParams c;
  const SystemState<2> state = cell_state(mesh);
  const auto h0 = jittered_field(std::vector<Vec<2>>(mesh.nodes.size(), Vec<2>::UnitY()), 0.3, 7u);
  AxisymmetricNematicTerm substepped(0, mesh, {}, c, h0);
  substepped.set_max_substeps(4);
  const auto limits = substepped.step_limits(state);
  ASSERT_EQ(limits[0].mechanism, "director_diffusion_substepped");
  const double own_limit = limits[0].dt / (4 * AxisymmetricNematicTerm::kSubstepFraction);
  const double dt = 3.2 * own_limit;
  AxisymmetricNematicTerm plain(0, mesh, {}, c, h0);
  substepped.advance(state, dt);
  EXPECT_EQ(substepped.last_substeps(), 4);
  for (int k = 0; k < 4; ++k) plain.advance(state, dt / 4);
  for (int n = 0; n < mesh.node_count(); ++n) EXPECT_EQ(substepped.director()[n], plain.director()[n]) << n;
  const double start = largest_norm(substepped.director());
  AxisymmetricNematicTerm unstable(0, mesh, {}, c, substepped.director());
  for (int k = 0; k < 40; ++k) substepped.advance(state, dt);
  EXPECT_LE(largest_norm(substepped.director()), start);
  int steps = 0;
  while (steps < 200 && largest_norm(unstable.director()) <= 1e3 * start) {
    unstable.advance(state, dt);
    ++steps;
  }
  EXPECT_GT(largest_norm(unstable.director()), 1e3 * start) << "after " << steps << " plain steps";
}

// Implicit diffusion: at 0.002 of the explicit limit one backward-Euler step agrees with one
// forward-Euler step to O(dt gamma lambda) of the change (dt gamma lambda <= 0.004 here: 1e-2 of
// it); at 20 times the limit
// ten steps keep |h| bounded, the held nodes on the unit normals and h_r = 0 on the axis.
TEST(AxisymmetricNematic, ImplicitDiffusionAgreesAtSmallStepsAndIsStableAtLargeOnes) {
  const Mesh<2> mesh = half_ball(4, 2);
  const NematicParams c;
  SystemState<2> state = cell_state(mesh);
  const auto h0 = jittered_field(AxisymmetricNematicTerm::radial_director(mesh.nodes, Vec<2>::Zero()), 0.2, 8u);
  AxisymmetricNematicTerm explicit_term(0, mesh, mesh.face_sets.at("outer"), c, h0);
  const double limit = explicit_term.step_limits(state)[0].dt;
  NematicParams implicit_constants = c;
  implicit_constants.implicit_diffusion = true;
  AxisymmetricNematicTerm implicit_term(0, mesh, mesh.face_sets.at("outer"), implicit_constants, h0);
  ASSERT_EQ(implicit_term.step_limits(state).size(), 1u);
  const std::vector<Vec<2>> start = implicit_term.director();
  explicit_term.advance(state, 0.002 * limit);
  implicit_term.advance(state, 0.002 * limit);
  EXPECT_GT(implicit_term.last_diffusion_iterations(), 0);
  double change = 0.0, difference = 0.0;
  for (int n = 0; n < mesh.node_count(); ++n) {
    change = std::max(change, (explicit_term.director()[n] - start[n]).norm());
    difference = std::max(difference, (explicit_term.director()[n] - implicit_term.director()[n]).norm());
  }
  EXPECT_GT(change, 0.0);
  EXPECT_LE(difference, 1e-2 * change);
  record_measurement("small_step_difference_over_change", difference / change);
  const double bound = std::max(1.0, largest_norm(implicit_term.director()));
  for (int k = 0; k < 10; ++k) implicit_term.advance(state, 20.0 * limit);
  EXPECT_EQ(implicit_term.diffusion_solves(), 11);
  EXPECT_LE(largest_norm(implicit_term.director()), bound * (1.0 + 1e-9));
  const auto normals = implicit_term.anchored_normals(state.bodies[0].x);
  for (std::size_t i = 0; i < normals.size(); ++i) {
    EXPECT_EQ(implicit_term.director()[implicit_term.anchored_nodes()[i]], normals[i]);
  }
  for (const int node : implicit_term.axis_nodes()) EXPECT_EQ(implicit_term.director()[node][0], 0.0);
  EXPECT_THROW(implicit_term.set_max_substeps(4), std::invalid_argument);
}

// The implicit step rotates before it diffuses: y = h^(n+1) solves the backward-Euler system
//   M_a (y_a - R_a h*_a) + dt gamma (K y)_a = 0   (h* = h^n + dt r_0, R_a the Cayley rotation)
// at every free component, so the rotation's short-wavelength part is damped with the rest (the
// header comment's "Implicit diffusion"). Spin from the shear v = (0, b r), l = [[0, 0], [b, 0]]
// exactly on any mesh (l_zr zeroed on the axis, hoop rate 0), b dt = 0.5 rad, at 200 times the
// explicit limit. The residual, from the public K y + M r(y) and M, is at most the conjugate
// gradients' stop kDiffusionTolerance |M R h*| (Euclidean over the free components; measured
// 4.9e-9 of |M R h*|); the 1 % above the stop is room for the round-off between the recurrence's
// residual, which the solver stops on, and this recomputed one. The same residual with R h*
// replaced by h* is 2.5e-1 of |M R h*|, and the former scheme (the rotation applied after the
// solve) fails the first check at 8.7e-2 of it: the check sees the order of the two.
TEST(AxisymmetricNematic, ImplicitStepRotatesBeforeTheDiffusionSolve) {
  const Mesh<2> mesh = half_ball(4, 2);
  NematicParams c;
  c.implicit_diffusion = true;
  SystemState<2> state = cell_state(mesh);
  const auto h0 = jittered_field(AxisymmetricNematicTerm::radial_director(mesh.nodes, Vec<2>::Zero()), 0.2, 8u);
  NematicParams explicit_constants = c;
  explicit_constants.implicit_diffusion = false;
  const double limit = AxisymmetricNematicTerm(0, mesh, mesh.face_sets.at("outer"), explicit_constants, h0)
                           .step_limits(state)[0]
                           .dt;
  const double dt = 200.0 * limit;
  const double shear = 0.5 / dt;  // 1/s: b dt = 0.5
  for (int n = 0; n < mesh.node_count(); ++n) state.bodies[0].v[n] = Vec<2>(0.0, shear * mesh.nodes[n][0]);
  AxisymmetricNematicTerm term(0, mesh, mesh.face_sets.at("outer"), c, h0);
  BodyForces<2> forces = fixtures::zero_forces(state);
  term.add_forces(state, forces);  // the operators of x^n = x: what advance() then uses
  const std::vector<Vec<2>> start = term.director();
  term.advance(state, dt);
  const std::vector<Vec<2>> y = term.director();
  const std::vector<double> masses = term.lumped_masses(state.bodies[0].x);
  const std::vector<Vec<2>> gradient = term.director_free_energy_gradient(state.bodies[0].x, y);
  const Eigen::Matrix2d l_off_axis{{0.0, 0.0}, {shear, 0.0}};
  double residual = 0.0, unrotated_residual = 0.0, rhs = 0.0;
  for (int n = 0; n < mesh.node_count(); ++n) {
    if (term.is_anchored(n)) continue;  // Dirichlet rows: the surface normal
    const Eigen::Matrix2d l = on_axis(mesh, n) ? Eigen::Matrix2d::Zero() : l_off_axis;
    const Eigen::Matrix2d rotation = cayley_rotation<2>(0.5 * (l - l.transpose()), dt);
    const Vec<2> predicted =
        start[n] + dt * axisymmetric_director_rate_without_spin(start[n], Vec<2>::Zero(), l, 0.0, c);
    const Vec<2> stiffness = gradient[n] - masses[n] * landau_ginzburg_force<2>(y[n], c.epsilon);  // (K y)_n
    const Vec<2> free = on_axis(mesh, n) ? Vec<2>(0.0, 1.0) : Vec<2>(1.0, 1.0);
    const Vec<2> row = masses[n] * (y[n] - rotation * predicted) + dt * c.gamma * stiffness;
    const Vec<2> unrotated_row = masses[n] * (y[n] - predicted) + dt * c.gamma * stiffness;
    residual += row.cwiseProduct(free).squaredNorm();
    unrotated_residual += unrotated_row.cwiseProduct(free).squaredNorm();
    rhs += (masses[n] * (rotation * predicted)).cwiseProduct(free).squaredNorm();
  }
  residual = std::sqrt(residual);
  unrotated_residual = std::sqrt(unrotated_residual);
  rhs = std::sqrt(rhs);
  EXPECT_GT(term.last_diffusion_iterations(), 0);
  EXPECT_LE(residual, 1.01 * AxisymmetricNematicTerm::kDiffusionTolerance * rhs);
  EXPECT_GT(unrotated_residual, 1e3 * AxisymmetricNematicTerm::kDiffusionTolerance * rhs);
  record_measurement("backward_euler_residual_over_rhs", residual / rhs);
  record_measurement("unrotated_residual_over_rhs", unrotated_residual / rhs);
  for (const int node : term.axis_nodes()) EXPECT_EQ(term.director()[node][0], 0.0);
}

// internal_state() holds all the term needs: a fresh term restored from it continues bit for bit.
TEST(AxisymmetricNematic, CheckpointRoundTripIsBitwise) {
  const Mesh<2> mesh = half_ball(4, 2);
  const NematicParams c;
  const auto make = [&] {
    return AxisymmetricNematicTerm(0, mesh, mesh.face_sets.at("outer"), c,
                                   AxisymmetricNematicTerm::radial_director(mesh.nodes, Vec<2>::Zero()));
  };
  SystemState<2> state = cell_state(mesh);
  std::mt19937 random(9u);
  std::uniform_real_distribution<double> uniform(-1.0, 1.0);
  for (int n = 0; n < mesh.node_count(); ++n) {
    state.bodies[0].v[n] = Vec<2>(on_axis(mesh, n) ? 0.0 : uniform(random), uniform(random));
  }
  const double dt = 1e-10;
  const auto run = [&](AxisymmetricNematicTerm& term, SystemState<2>& s, int steps) {
    std::vector<std::vector<Vec<2>>> forces;
    for (int k = 0; k < steps; ++k) {
      for (int n = 0; n < mesh.node_count(); ++n) s.bodies[0].x[n] += dt * s.bodies[0].v[n];
      term.advance(s, dt);
      BodyForces<2> f = fixtures::zero_forces(s);
      term.add_forces(s, f);
      forces.push_back(f[0]);
    }
    return forces;
  };
  AxisymmetricNematicTerm original = make();
  run(original, state, 3);
  const TermStateArrays saved = original.internal_state();
  SystemState<2> copy = state;
  const auto continued = run(original, state, 2);
  AxisymmetricNematicTerm restored = make();
  restored.restore_internal_state(saved);
  const auto resumed = run(restored, copy, 2);
  EXPECT_EQ(continued, resumed);
  EXPECT_EQ(original.director(), restored.director());
  EXPECT_EQ(original.energy(state).external_work, restored.energy(copy).external_work);
  TermStateArrays broken = saved;
  broken[0].second.pop_back();
  EXPECT_THROW(restored.restore_internal_state(broken), std::invalid_argument);
}

// Construction refuses what the twin cannot hold.
TEST(AxisymmetricNematic, RejectsBadInput) {
  const Mesh<2> mesh = half_ball(4, 2);
  const NematicParams c;
  const std::vector<Vec<2>> h(mesh.nodes.size(), Vec<2>::UnitY());
  EXPECT_THROW(AxisymmetricNematicTerm(0, mesh, {}, c, std::vector<Vec<2>>(3, Vec<2>::UnitY())), std::invalid_argument);
  Mesh<2> crossing = mesh;
  crossing.nodes[mesh.node_sets.at("axis")[0]][0] = -1e-8;
  EXPECT_THROW(AxisymmetricNematicTerm(0, crossing, {}, c, h), std::invalid_argument);
  NematicParams negative = c;
  negative.gamma = -1.0;
  EXPECT_THROW(AxisymmetricNematicTerm(0, mesh, {}, negative, h), std::invalid_argument);
  NematicParams both = c;
  both.max_substeps = 4;
  both.implicit_diffusion = true;
  EXPECT_THROW(AxisymmetricNematicTerm(0, mesh, {}, both, h), std::invalid_argument);
}

}  // namespace
}  // namespace cellspread
