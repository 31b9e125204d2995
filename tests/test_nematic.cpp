// The nematic director and stress (core/nematic): objectivity of the Eq. 29 rate, the director
// update as gradient descent of its discrete free energy (checked against central
// differences), the radial director's molecular field against Eq. 45, force and moment
// balance of the asymmetric assembly, surface anchoring, checkpoint round trip, thread-count
// independence, and the term in the paper's calibrated 3D scene.

#include "helpers/measurement.hpp"
#include "cell/nematic_term.hpp"
#include "helpers/bodies.hpp"
#include "helpers/jitter.hpp"
#include "mesh/box.hpp"
#include "mesh/generators.hpp"
#include "mesh/quality.hpp"
#include "params/study.hpp"
#include "scene/dynamics.hpp"
#include "solver/leapfrog_integrator.hpp"

#include <Eigen/Geometry>
#include <gtest/gtest.h>
#include <omp.h>

#include <cmath>
#include <cstring>
#include <random>
#include <vector>

namespace cellspread {
namespace {

using fixtures::record_measurement;

using fixtures::jittered;
using fixtures::random_field;
using fixtures::single_body;

constexpr double micron = 1e-6;

/// The paper's constants (Sec. 3.1): the [nematic] section's defaults, checked here.
NematicParams paper_constants() {
  const NematicParams c;
  EXPECT_EQ(c.eta, 5.0e-8);
  EXPECT_EQ(c.nu1, 2.0);
  EXPECT_EQ(c.nu2, 2.0);
  EXPECT_EQ(c.epsilon, 1.0e-4);
  EXPECT_EQ(c.gamma, 1.0e-4);
  EXPECT_EQ(c.xi, 1.0e-5);
  EXPECT_EQ(c.lambda, 1.0);
  return c;
}

template <int dim>
Mesh<dim> small_ball() {
  return make_ball<dim>({5.0 * micron, 3, 2, 0.4, 1.0}, Vec<dim>::Zero());
}

template <int dim>
Eigen::Matrix<double, dim, dim> rotation_matrix(double angle) {
  if constexpr (dim == 3) {
    return Eigen::AngleAxisd(angle, Vec<3>(0.3, -1.0, 0.6).normalized()).toRotationMatrix();
  } else {
    return Eigen::Rotation2Dd(angle).toRotationMatrix();
  }
}

template <typename T>
class NematicDims : public ::testing::Test {};
using Dims = ::testing::Types<std::integral_constant<int, 2>, std::integral_constant<int, 3>>;
TYPED_TEST_SUITE(NematicDims, Dims);

// Eq. 29: Dh/Dt + l^T h transforms as Q (Dh/Dt + l^T h) under x* = Q x + c(t): with
// h* = Q h, l* = Q l Q^T + Omega and (Dh/Dt)* = Omega Q h + Q Dh/Dt, the material rate the
// director obeys must satisfy (Dh/Dt)* = Omega Q h + Q Dh/Dt for the objective right-hand side.
TYPED_TEST(NematicDims, Eq29RateIsObjective) {
  constexpr int dim = TypeParam::value;
  using Tensor = NematicTensor<dim>;
  std::mt19937 random(7u);
  std::uniform_real_distribution<double> uniform(-1.0, 1.0);
  const NematicParams c = paper_constants();
  for (int trial = 0; trial < 20; ++trial) {
    Vec<dim> h, laplacian;
    Tensor l, omega_raw;
    for (int i = 0; i < dim; ++i) {
      h[i] = uniform(random);
      laplacian[i] = 1e10 * uniform(random);  // 1/m^2, the size of 1/r^2 on the cell
      for (int j = 0; j < dim; ++j) {
        l(i, j) = 1e4 * uniform(random);
        omega_raw(i, j) = 1e4 * uniform(random);
      }
    }
    const Tensor omega = omega_raw - omega_raw.transpose();
    const Tensor q = rotation_matrix<dim>(0.4 + trial);
    const Vec<dim> rate = director_material_rate<dim>(h, laplacian, l, c);
    const Vec<dim> rate_star =
        director_material_rate<dim>(q * h, q * laplacian, q * l * q.transpose() + omega, c);
    const Vec<dim> expected = omega * q * h + q * rate;
    EXPECT_LE((rate_star - expected).norm(), 1e-12 * (rate.norm() + (omega * h).norm()));
    // The spin split used by the update: rate = w h + rate_without_spin.
    const Tensor spin = 0.5 * (l - l.transpose());
    EXPECT_LE((rate - spin * h - director_rate_without_spin<dim>(h, laplacian, l, c)).norm(), 1e-12 * rate.norm());
  }
}

// The discrete free energy F = 1/2 h^T K h + sum M_a R(h_a) and its gradient: central
// differences with a step 1e-6 of |h| ~ 1 (truncation (1e-6)^2, round-off eps F / 1e-6 ~ 1e-10
// relative): 1e-6 relative to the gradient's scale.
TYPED_TEST(NematicDims, FreeEnergyGradientMatchesCentralDifferences) {
  constexpr int dim = TypeParam::value;
  const Mesh<dim> mesh = small_ball<dim>();
  NematicParams c = paper_constants();
  c.epsilon = 2.0 * micron;  // so that the Landau part is comparable to the Frank part
  const auto x = jittered<dim>(mesh.nodes, 0.1 * micron, 1u);
  auto h = jittered<dim>(NematicTerm<dim>::radial_director(mesh.nodes, Vec<dim>(Vec<3>(0.3, 0.2, 0.1).head<dim>() * micron)),
                         0.3, 2u);
  NematicTerm<dim> term(0, mesh, {}, c, h);
  const auto gradient = term.director_free_energy_gradient(x, h);
  double scale = 0.0;
  for (const auto& g : gradient) scale = std::max(scale, g.norm());
  const double step = 1e-6;
  for (int node = 0; node < mesh.node_count(); node += 7) {
    for (int d = 0; d < dim; ++d) {
      auto plus = h;
      auto minus = h;
      plus[node][d] += step;
      minus[node][d] -= step;
      const double numeric = (term.director_free_energy(x, plus) - term.director_free_energy(x, minus)) / (2.0 * step);
      EXPECT_NEAR(numeric, gradient[node][d], 1e-6 * scale) << "node " << node << " component " << d;
    }
  }
}

// Without flow and anchoring one advance() is forward Euler on dh/dt = gamma (lap h - r(h))
// = -gamma dF/dh / M: the director descends its free energy.
TYPED_TEST(NematicDims, AdvanceWithoutFlowDescendsTheFreeEnergy) {
  constexpr int dim = TypeParam::value;
  const Mesh<dim> mesh = small_ball<dim>();
  NematicParams c = paper_constants();
  c.epsilon = 2.0 * micron;
  const auto h0 = jittered<dim>(std::vector<Vec<dim>>(mesh.nodes.size(), Vec<dim>::UnitX()), 0.3, 3u);
  NematicTerm<dim> term(0, mesh, {}, c, h0);
  SystemState<dim> state = single_body(mesh);
  const double dt = 0.2 * term.step_limits(state)[0].dt;
  const auto laplacian = term.nodal_laplacian(mesh.nodes, h0);
  const double energy_before = term.director_free_energy(mesh.nodes, h0);
  term.advance(state, dt);
  for (int n = 0; n < mesh.node_count(); ++n) {
    const Vec<dim> expected = h0[n] + dt * c.gamma * (laplacian[n] - landau_ginzburg_force<dim>(h0[n], c.epsilon));
    EXPECT_LE((term.director()[n] - expected).norm(), 1e-14) << "node " << n;
  }
  EXPECT_LT(term.director_free_energy(mesh.nodes, term.director()), energy_before);
}

// Eq. 45 says s0 = -eta h0 / r^2 for the radial director. In fact lap(x/|x|) = -(dim - 1) x/|x|^3,
// so s0 = +(dim - 1) eta h0 / r^2 (2 eta h0 / r^2 in 3D): the printed formula has the wrong
// sign and, in 3D, half the size. Checked on a uniform box away from the hedgehog's core,
// where the lumped Laplacian is second order: (spacing / r)^2 ~ 1e-3 relative; 1e-2 allowed.
TYPED_TEST(NematicDims, RadialMolecularFieldIsDimMinusOneEtaOverRSquared) {
  constexpr int dim = TypeParam::value;
  const double side = 5.0 * micron;
  Vec<dim> lower = Vec<dim>::Constant(-0.5 * side);
  Vec<dim> upper = Vec<dim>::Constant(0.5 * side);
  lower[0] = 3.0 * side;
  upper[0] = 4.0 * side;
  std::array<int, dim> cells;
  cells.fill(8);
  const Mesh<dim> mesh = make_box<dim>(lower, upper, cells);
  const auto h = NematicTerm<dim>::radial_director(mesh.nodes, Vec<dim>::Zero());
  const NematicParams c = paper_constants();
  NematicTerm<dim> term(0, mesh, {}, c, h);
  const auto s = term.nodal_molecular_field(mesh.nodes, h);
  int checked = 0;
  for (int n = 0; n < mesh.node_count(); ++n) {
    bool interior = true;
    for (int d = 0; d < dim; ++d) {
      interior = interior && mesh.nodes[n][d] > lower[d] + 1e-3 * side && mesh.nodes[n][d] < upper[d] - 1e-3 * side;
    }
    if (!interior) continue;
    const double r = mesh.nodes[n].norm();
    const Vec<dim> expected = ((dim - 1) * c.eta / (r * r)) * h[n];
    EXPECT_LE((s[n] - expected).norm(), 1e-2 * expected.norm()) << "node " << n;
    ++checked;
  }
  EXPECT_GT(checked, 0);
}

// nematic.core_radius: inside the core the initial director is the linear field x / r_c, whose Q1
// Laplacian vanishes at every interior node (the element gradients' sums cancel for a linear
// field), so there s0 = 0 instead of Eq. 45's (dim - 1) eta / r^2; outside it is the unit hedgehog.
// The box lies inside the core (corners at 0.87 r_c in 3D). Tolerance: round-off of the nodal
// sums, whose terms are ~ eta / (h_e r_c) = 4 x eta / r_c^2 here, 1e-9 of the core's bound.
TYPED_TEST(NematicDims, CoreRadiusMakesTheInitialMolecularFieldVanishInTheCore) {
  constexpr int dim = TypeParam::value;
  const double core = 5.0 * micron;
  const Mesh<dim> mesh = make_box<dim>(Vec<dim>::Constant(-0.5 * core), Vec<dim>::Constant(0.5 * core), [] {
    std::array<int, dim> cells;
    cells.fill(8);
    return cells;
  }());
  const auto h = NematicTerm<dim>::radial_director(mesh.nodes, Vec<dim>::Zero(), core);
  for (int n = 0; n < mesh.node_count(); ++n) {
    ASSERT_NEAR((h[n] - mesh.nodes[n] / core).norm(), 0.0, 1e-15) << "node " << n;
  }
  const auto unit = NematicTerm<dim>::radial_director(std::vector<Vec<dim>>{Vec<dim>::Constant(core)}, Vec<dim>::Zero(),
                                                      core);
  EXPECT_NEAR(unit[0].norm(), 1.0, 1e-15);  // outside the core: the unit hedgehog
  const NematicParams c = paper_constants();
  NematicTerm<dim> term(0, mesh, {}, c, h);
  const auto s = term.nodal_molecular_field(mesh.nodes, h);
  const double bound = (dim - 1) * c.eta / (core * core);
  int checked = 0;
  for (int n = 0; n < mesh.node_count(); ++n) {
    if ((mesh.nodes[n].cwiseAbs().maxCoeff()) > 0.5 * core - 1e-3 * core) continue;  // interior only
    EXPECT_LE(s[n].norm(), 1e-9 * bound) << "node " << n;
    ++checked;
  }
  EXPECT_EQ(checked, dim == 2 ? 49 : 343);
}

// sum_a x_a (x) grad N_a = 1 and sum_a grad N_a = 0: the assembled forces have no net force,
// and their net moment is the integral of the dipole moment m (Eq. 43), on a distorted mesh
// with a random director. Round-off relative to sum |x| |f|.
TYPED_TEST(NematicDims, ForcesHaveNoNetForceAndMomentIsTheDipoleIntegral) {
  constexpr int dim = TypeParam::value;
  const Mesh<dim> mesh = small_ball<dim>();
  const auto h = jittered<dim>(NematicTerm<dim>::radial_director(mesh.nodes, Vec<dim>::Zero()), 0.5, 4u);
  NematicTerm<dim> term(0, mesh, {}, paper_constants(), h);
  SystemState<dim> state = single_body(mesh);
  state.bodies[0].x = jittered<dim>(mesh.nodes, 0.2 * micron, 5u);
  const auto& x = state.bodies[0].x;
  std::vector<Vec<dim>> f(x.size());
  term.nematic_forces(x, f);
  Vec<dim> net = Vec<dim>::Zero();
  DipoleMoment<dim> moment = DipoleMoment<dim>::Zero();
  double scale = 0.0;
  for (std::size_t n = 0; n < x.size(); ++n) {
    net += f[n];
    scale += x[n].norm() * f[n].norm();
    if constexpr (dim == 3) {
      moment += x[n].cross(f[n]);
    } else {
      moment[0] += x[n].x() * f[n].y() - x[n].y() * f[n].x();
    }
  }
  const auto fields = term.element_fields(state);
  Mesh<dim> current = mesh;
  current.nodes = x;
  DipoleMoment<dim> integral = DipoleMoment<dim>::Zero();
  for (int e = 0; e < mesh.element_count(); ++e) integral += fields.dipole[e] * element_volume<dim>(current, e);
  double force_scale = 0.0;
  for (const auto& value : f) force_scale += value.norm();
  EXPECT_LE(net.norm(), 1e-13 * force_scale);
  EXPECT_LE((moment - integral).norm(), 1e-12 * scale);
  EXPECT_GT(integral.norm(), 1e-6 * scale);  // the random director does carry a torque
}

// The anchored nodes hold the outward unit normal of the current surface; on the ball it is
// within the facet angle of the radial direction.
TYPED_TEST(NematicDims, AnchoredNodesHoldTheOutwardNormal) {
  constexpr int dim = TypeParam::value;
  const Mesh<dim> mesh = small_ball<dim>();
  NematicTerm<dim> term(0, mesh, mesh.face_sets.at("outer"), paper_constants(),
                        std::vector<Vec<dim>>(mesh.nodes.size(), Vec<dim>::Zero()));
  ASSERT_EQ(term.anchored_nodes(), mesh.node_sets.at("outer"));
  for (const int node : term.anchored_nodes()) {
    const Vec<dim>& h = term.director()[node];
    EXPECT_NEAR(h.norm(), 1.0, 1e-14);
    EXPECT_GT(h.dot(mesh.nodes[node].normalized()), 0.95) << "node " << node;
  }
  // After a rigid rotation and an advance the normals follow the surface.
  SystemState<dim> state = single_body(mesh);
  const auto q = rotation_matrix<dim>(1.1);
  for (auto& x : state.bodies[0].x) x = q * x;
  const std::vector<Vec<dim>> before = term.director();
  term.advance(state, 1e-12);
  for (const int node : term.anchored_nodes()) {
    EXPECT_LE((term.director()[node] - q * before[node]).norm(), 1e-13) << "node " << node;
  }
}

// The linear director h = x / R (what the anchored radial field relaxes to: harmonic, h = n on
// the sphere) has lap h = 0, so s = -eta lap h vanishes everywhere. On the free nodes the weak
// Laplacian of a linear field is exact (sum_a grad N_a = 0); on the held surface nodes (K h)_a / M_a
// is the boundary flux 2 |dh/dn| / h_e instead (~ 2 eta / (R h_e) = 2e4 Pa here) and the bulk
// field must be carried to them (extend_bulk_field_to_anchored_nodes). Scale eta / R^2 = 2e3 Pa:
// round-off of the mesh's sums, 1e-9 of it allowed.
TYPED_TEST(NematicDims, LinearDirectorHasNoMolecularFieldEvenOnTheAnchoredSurface) {
  constexpr int dim = TypeParam::value;
  const Mesh<dim> mesh = small_ball<dim>();
  const double radius = 5.0 * micron;
  std::vector<Vec<dim>> linear(mesh.nodes.size());
  for (std::size_t n = 0; n < linear.size(); ++n) linear[n] = mesh.nodes[n] / radius;
  const NematicParams c = paper_constants();
  NematicTerm<dim> term(0, mesh, mesh.face_sets.at("outer"), c, linear);
  const auto s = term.nodal_molecular_field(mesh.nodes, linear);
  const double scale = c.eta / (radius * radius);
  int held = 0;
  for (int n = 0; n < mesh.node_count(); ++n) {
    EXPECT_LE(s[n].norm(), 1e-9 * scale) << "node " << n << (term.is_anchored(n) ? " (held)" : " (free)");
    held += term.is_anchored(n) ? 1 : 0;
  }
  EXPECT_GT(held, 0);
}

// Free-surface anchoring (nematic_term.hpp): with a contact source that puts the faces of the
// bottom cap in contact, only nodes with a free face are held, each to the area-weighted normal
// of its FREE faces alone; the patch's inner nodes evolve by Eq. 26; when the contact source
// reports every face free again, every candidate node is held once more.
TYPED_TEST(NematicDims, AnchoredSetFollowsTheContactState) {
  constexpr int dim = TypeParam::value;
  const Mesh<dim> mesh = small_ball<dim>();
  const auto& faces = mesh.face_sets.at("outer");
  NematicTerm<dim> term(0, mesh, faces, paper_constants(), NematicTerm<dim>::radial_director(mesh.nodes, Vec<dim>::Zero()));
  // The bottom cap below z = -0.6 R is "in contact" (weight 1), a band of faces at weight
  // exactly 1/2 counts as in contact too (the threshold is inclusive), the rest is free (0).
  const double radius = 5.0 * micron;
  const auto face_height = [&](const std::vector<Vec<dim>>& x, int f) {
    double z = 0.0;
    for (const int node : faces[f]) z += x[node][dim - 1];
    return z / static_cast<double>(faces[f].size());
  };
  bool bottom_in_contact = true;
  term.anchor_free_surface_only([&](const SystemState<dim>& state, std::span<double> weights) {
    ASSERT_EQ(weights.size(), faces.size());
    for (std::size_t f = 0; f < faces.size(); ++f) {
      const double z = face_height(state.bodies[0].x, static_cast<int>(f));
      weights[f] = !bottom_in_contact ? 0.0 : z < -0.6 * radius ? 1.0 : z < -0.5 * radius ? 0.5 : 0.0;
    }
  });
  SystemState<dim> state = single_body(mesh);
  // Exactly radial everywhere before the step: a held node is reset to its facet normal
  // (0.09-0.15 from radial on this coarse ball), a free node stays near radial.
  term.set_director(NematicTerm<dim>::radial_director(mesh.nodes, Vec<dim>::Zero()));
  term.advance(state, 1e-12);

  std::vector<char> has_free_face(mesh.nodes.size(), 0), has_contact_face(mesh.nodes.size(), 0);
  std::vector<Vec<dim>> free_normal(mesh.nodes.size(), Vec<dim>::Zero());
  for (std::size_t f = 0; f < faces.size(); ++f) {
    const bool free = face_height(mesh.nodes, static_cast<int>(f)) >= -0.5 * radius;
    EXPECT_EQ(term.free_faces()[f] != 0, free) << "face " << f;
    Vec<dim> area;
    if constexpr (dim == 2) {
      const Vec<2> t = mesh.nodes[faces[f][1]] - mesh.nodes[faces[f][0]];
      area = Vec<2>(t.y(), -t.x());
    } else {
      area = 0.5 * (mesh.nodes[faces[f][2]] - mesh.nodes[faces[f][0]]).cross(mesh.nodes[faces[f][3]] - mesh.nodes[faces[f][1]]);
    }
    for (const int node : faces[f]) {
      (free ? has_free_face : has_contact_face)[node] = 1;
      if (free) free_normal[node] += area;
    }
  }
  int contact_line_nodes = 0, patch_nodes = 0;
  for (const int node : term.anchored_nodes()) {
    EXPECT_EQ(term.is_anchored(node), has_free_face[node] != 0) << "node " << node;
    if (has_free_face[node]) {
      // Same sums in the same face order as the term: equal to round-off of the normalisation.
      EXPECT_LE((term.director()[node] - free_normal[node].normalized()).norm(), 1e-14) << "node " << node;
      contact_line_nodes += has_contact_face[node];
    } else {
      ++patch_nodes;
      // Not reset to the contact faces' normal: one 1 ps step moves h from radial by
      // O(gamma dt / h_e^2) = 1e-4 m^2/s * 1e-12 s / (1 um)^2 = 1e-4, far below 1e-3.
      EXPECT_LE((term.director()[node] - mesh.nodes[node].normalized()).norm(), 1e-3) << "node " << node;
    }
  }
  EXPECT_GT(contact_line_nodes, 0);  // the scenario has a contact line and a patch inside it
  EXPECT_GT(patch_nodes, 0);

  bottom_in_contact = false;
  term.advance(state, 1e-12);
  for (const int node : term.anchored_nodes()) EXPECT_TRUE(term.is_anchored(node)) << "node " << node;
}

/// A few steps of a moving, deforming cell: advance then forces, as the integrator calls them.
template <int dim>
std::vector<Vec<dim>> run_steps(NematicTerm<dim>& term, SystemState<dim>& state, int steps, double dt) {
  BodyForces<dim> forces(1, std::vector<Vec<dim>>(state.bodies[0].x.size(), Vec<dim>::Zero()));
  for (int n = 0; n < steps; ++n) {
    auto& body = state.bodies[0];
    for (std::size_t i = 0; i < body.x.size(); ++i) body.x[i] += dt * body.v[i];
    term.advance(state, dt);
    for (auto& f : forces[0]) f.setZero();
    term.add_forces(state, forces);
  }
  return forces[0];
}

template <int dim>
SystemState<dim> moving_state(const Mesh<dim>& mesh) {
  SystemState<dim> state = single_body(mesh);
  state.bodies[0].v = random_field<dim>(mesh.nodes.size(), 0.1, 6u);
  return state;
}

bool bitwise_equal(const std::vector<Vec<3>>& a, const std::vector<Vec<3>>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(Vec<3>)) == 0;
}

/// Three steps of dt of the term on the paper's cell mesh, anchored on its outer faces and moving,
/// on `threads` threads: the last forces, the director, which nodes were held, and the diffusion
/// solve's iterations (implicit_diffusion only).
struct PaperCellSteps {
  std::vector<Vec<3>> forces, director;
  std::vector<char> held;
  long long diffusion_iterations = 0;
};

PaperCellSteps paper_cell_steps(const Mesh<3>& mesh, int threads, double dt, bool implicit_diffusion) {
  const int previous = omp_get_max_threads();
  omp_set_num_threads(threads);
  NematicTerm<3> term(0, mesh, mesh.face_sets.at("outer"), paper_constants(),
                      NematicTerm<3>::radial_director(mesh.nodes, Vec<3>::Zero()));
  term.set_implicit_diffusion(implicit_diffusion);
  SystemState<3> state = moving_state(mesh);
  PaperCellSteps steps;
  steps.forces = run_steps(term, state, 3, dt);
  omp_set_num_threads(previous);
  steps.director = term.director();
  for (int n = 0; n < mesh.node_count(); ++n) steps.held.push_back(term.is_anchored(n) ? 1 : 0);
  steps.diffusion_iterations = term.diffusion_iterations_total();
  return steps;
}

// The paper's cell mesh (4000 hex8, above the parallel thresholds): forces and director the
// same bit for bit with 1 and 2 threads.
TEST(Nematic, SameForcesAndDirectorForOneAndTwoThreads) {
  const Mesh<3> mesh = make_ball<3>({5.0 * micron, 10, 5, 0.358, 1.0}, Vec<3>::Zero());
  const auto one = paper_cell_steps(mesh, 1, 1e-10, false);
  const auto two = paper_cell_steps(mesh, 2, 1e-10, false);
  EXPECT_TRUE(bitwise_equal(one.forces, two.forces));
  EXPECT_TRUE(bitwise_equal(one.director, two.director));
}

// internal_state() holds all the term needs: a fresh term restored from it continues bit for bit.
TEST(Nematic, CheckpointRoundTripIsBitwise) {
  const Mesh<3> mesh = small_ball<3>();
  const auto make = [&] {
    return NematicTerm<3>(0, mesh, mesh.face_sets.at("outer"), paper_constants(),
                          NematicTerm<3>::radial_director(mesh.nodes, Vec<3>::Zero()));
  };
  NematicTerm<3> original = make();
  SystemState<3> state = moving_state(mesh);
  run_steps(original, state, 3, 1e-10);
  const TermStateArrays saved = original.internal_state();
  SystemState<3> copy = state;
  const auto continued = run_steps(original, state, 2, 1e-10);
  const SystemState<3> final_state = state;

  NematicTerm<3> restored = make();
  restored.restore_internal_state(saved);
  const auto resumed = run_steps(restored, copy, 2, 1e-10);
  EXPECT_TRUE(bitwise_equal(continued, resumed));
  EXPECT_TRUE(bitwise_equal(original.director(), restored.director()));
  EXPECT_EQ(original.energy(final_state).external_work, restored.energy(copy).external_work);

  TermStateArrays broken = saved;
  broken[0].second.pop_back();
  EXPECT_THROW(restored.restore_internal_state(broken), std::invalid_argument);
}

// The director_diffusion limit on a grid of cubes of side a is exactly a^2 / (2 gamma): the
// lumped Q1 Laplacian's largest eigenvalue 4 / a^2 (the mode alternating along one axis),
// forward Euler stable to 2 / (gamma 4 / a^2). Eigen-solver round-off: 1e-12 relative.
TYPED_TEST(NematicDims, DirectorDiffusionLimitOnCubesIsSquareSideOverTwoGamma) {
  constexpr int dim = TypeParam::value;
  const double side = 0.5 * micron;
  std::array<int, dim> cells;
  cells.fill(3);
  const Mesh<dim> mesh = make_box<dim>(Vec<dim>::Zero(), Vec<dim>::Constant(3.0 * side), cells);
  const NematicParams c = paper_constants();
  NematicTerm<dim> term(0, mesh, {}, c, std::vector<Vec<dim>>(mesh.nodes.size(), Vec<dim>::UnitX()));
  const auto limits = term.step_limits(single_body(mesh));
  ASSERT_EQ(limits[0].mechanism, "director_diffusion");
  EXPECT_NEAR(limits[0].dt, side * side / (2.0 * c.gamma), 1e-12 * side * side / c.gamma);
}

// Director substeps (nematic.max_substeps), on a box of cubes with the natural condition, where
// the element bound of the diffusion limit is the exact one (the mode alternating along an axis
// is an eigenvector of M^-1 K, eigenvalue 4 / a^2). With the velocity zero (fixed geometry) one
// step of dt split into K substeps is K plain steps of dt / K, bit for bit; at dt = 3.2 times the
// director's own limit plain steps blow up (that mode's factor 1 - 2 * 3.2 = -5.4 a step) while
// K = 4 substeps keep |h| bounded by its initial maximum (diffusion only smooths).
TEST(Nematic, SubstepsEqualPlainStepsAndStabiliseDiffusion) {
  std::array<int, 3> cells;
  cells.fill(6);
  const Mesh<3> mesh = make_box<3>(Vec<3>::Zero(), Vec<3>::Constant(3.0 * micron), cells);
  const auto h0 = jittered<3>(std::vector<Vec<3>>(mesh.nodes.size(), Vec<3>::UnitZ()), 0.3, 7u);
  const SystemState<3> state = single_body(mesh);
  const auto largest = [](const std::vector<Vec<3>>& h) {
    double m = 0.0;
    for (const auto& v : h) m = std::max(m, v.norm());
    return m;
  };
  NematicTerm<3> substepped(0, mesh, {}, paper_constants(), h0);
  substepped.set_max_substeps(4);
  const auto limits = substepped.step_limits(state);
  ASSERT_EQ(limits[0].mechanism, "director_diffusion_substepped");
  const double own_limit = limits[0].dt / (4 * NematicTerm<3>::kSubstepFraction);
  const double dt = 3.2 * own_limit;  // ceil(3.2 / 0.8) = 4 substeps
  NematicTerm<3> plain(0, mesh, {}, paper_constants(), h0);
  substepped.advance(state, dt);
  EXPECT_EQ(substepped.last_substeps(), 4);
  for (int k = 0; k < 4; ++k) plain.advance(state, dt / 4);
  for (int n = 0; n < mesh.node_count(); ++n) {
    EXPECT_EQ(substepped.director()[n], plain.director()[n]) << "node " << n;
  }
  const double start = largest(substepped.director());
  NematicTerm<3> unstable(0, mesh, {}, paper_constants(), substepped.director());
  for (int k = 0; k < 40; ++k) substepped.advance(state, dt);
  EXPECT_LE(largest(substepped.director()), start);
  // Stop at a growth of 1e3: run on, the field would overflow, which the sanitizer build traps.
  int steps = 0;
  while (steps < 40 && largest(unstable.director()) <= 1e3 * start) {
    unstable.advance(state, dt);
    ++steps;
  }
  EXPECT_GT(largest(unstable.director()), 1e3 * start) << "after " << steps << " plain steps";
}

// Substeps after an add_forces (as in a run): the Laplacian of the substeps 2..K is evaluated
// at the cached Gauss geometry of x^n. With the velocity zero, one step split into K substeps
// is again K plain steps of dt / K (each after its own add_forces, i.e. a full pass at the same
// positions): bit for bit below kElementMatrixSubsteps substeps, to round-off from there on
// (element matrices K_e, another summation order). Both routes are bit for bit the same on 1
// and 2 threads (the box has more elements than the parallel threshold).
TEST(Nematic, SubstepsAfterForcesReuseTheGeometryOfTheStep) {
  std::array<int, 3> cells;
  cells.fill(9);
  const Mesh<3> mesh = make_box<3>(Vec<3>::Zero(), Vec<3>::Constant(3.0 * micron), cells);
  const std::vector<Vec<3>> x = jittered<3>(mesh.nodes, 0.03 * micron, 5u);  // not a grid of cubes
  SystemState<3> state = single_body(mesh);
  state.bodies[0].x = x;
  const auto h0 = jittered<3>(std::vector<Vec<3>>(mesh.nodes.size(), Vec<3>::UnitZ()), 0.3, 7u);
  BodyForces<3> forces(1, std::vector<Vec<3>>(mesh.nodes.size(), Vec<3>::Zero()));
  static_assert(NematicTerm<3>::kElementMatrixSubsteps >= 3, "the modal route below needs 2 substeps or more");
  for (const int substeps : {NematicTerm<3>::kElementMatrixSubsteps - 1, NematicTerm<3>::kElementMatrixSubsteps + 1}) {
    std::vector<std::vector<Vec<3>>> directors;
    for (const int threads : {1, 2}) {
      const int previous = omp_get_max_threads();
      omp_set_num_threads(threads);
      NematicTerm<3> substepped(0, mesh, {}, paper_constants(), h0);
      substepped.set_max_substeps(8);
      const auto limits = substepped.step_limits(state);
      const double own_limit = limits[0].dt / (8 * NematicTerm<3>::kSubstepFraction);
      const double dt = (substeps - 0.5) * NematicTerm<3>::kSubstepFraction * own_limit;
      NematicTerm<3> plain(0, mesh, {}, paper_constants(), h0);
      substepped.add_forces(state, forces);
      substepped.advance(state, dt);
      EXPECT_EQ(substepped.last_substeps(), substeps);
      for (int k = 0; k < substeps; ++k) {
        plain.add_forces(state, forces);
        plain.advance(state, dt / substeps);
      }
      omp_set_num_threads(previous);
      for (int n = 0; n < mesh.node_count(); ++n) {
        if (substeps < NematicTerm<3>::kElementMatrixSubsteps) {
          ASSERT_EQ(substepped.director()[n], plain.director()[n]) << substeps << " substeps, node " << n;
        } else {
          ASSERT_LE((substepped.director()[n] - plain.director()[n]).norm(), 1e-13 * plain.director()[n].norm())
              << substeps << " substeps, node " << n;
        }
      }
      directors.push_back(substepped.director());
    }
    EXPECT_EQ(directors[0], directors[1]) << substeps << " substeps: 1 and 2 threads differ";
  }
}

// Implicit diffusion (nematic.implicit_diffusion) on a box of cubes with the natural condition
// and v = 0: the mode alternating along x, h = delta (-1)^i e_x, is an eigenvector of M^-1 K
// with eigenvalue 4 / a^2 (as above), and the rate without diffusion, -gamma r(h), scales it
// alike at every node, so one backward-Euler step is analytic:
//     h^(n+1) = h* / (1 + dt gamma 4 / a^2),   h* = h^n + dt r_0(h^n).
// At dt = 50 times the explicit limit a^2 / (2 gamma) (the factor 1/101), where plain steps blow
// up. Tolerance: the solve stops at a residual of kDiffusionTolerance |b|, and the error is at
// most the condition number (<= 1 + dt gamma 4 / a^2 = 101) times that, relative to |h*|. The
// step reports no diffusion limit, only Landau-Ginzburg's.
TEST(Nematic, ImplicitDiffusionDampsTheAlternatingModeAsBackwardEuler) {
  std::array<int, 3> cells;
  cells.fill(6);
  const double side = 3.0 * micron;
  const double a = side / 6;
  const Mesh<3> mesh = make_box<3>(Vec<3>::Zero(), Vec<3>::Constant(side), cells);
  const NematicParams c = paper_constants();
  const double delta = 0.1;
  std::vector<Vec<3>> h0(mesh.nodes.size());
  for (std::size_t n = 0; n < h0.size(); ++n) {
    const long i = std::lround(mesh.nodes[n][0] / a);
    h0[n] = (i % 2 == 0 ? delta : -delta) * Vec<3>::UnitX();
  }
  const SystemState<3> state = single_body(mesh);
  NematicTerm<3> term(0, mesh, {}, c, h0);
  term.set_implicit_diffusion(true);
  const auto limits = term.step_limits(state);
  ASSERT_EQ(limits.size(), 1u);
  EXPECT_EQ(limits[0].mechanism, "landau_ginzburg");
  const double dt = 50.0 * a * a / (2.0 * c.gamma);
  term.advance(state, dt);
  EXPECT_GT(term.last_diffusion_iterations(), 0);
  const double factor = 1.0 / (1.0 + dt * c.gamma * 4.0 / (a * a));
  const double tolerance = NematicTerm<3>::kDiffusionTolerance / factor;  // condition number x stop
  for (int n = 0; n < mesh.node_count(); ++n) {
    const Vec<3> explicit_part = h0[n] + dt * director_rate_without_spin<3>(h0[n], Vec<3>::Zero(), Eigen::Matrix3d::Zero(), c);
    const Vec<3> expected = factor * explicit_part;
    ASSERT_LE((term.director()[n] - expected).norm(), tolerance * explicit_part.norm()) << "node " << n;
  }
  // Substeps and the implicit diffusion exclude each other.
  EXPECT_THROW(term.set_max_substeps(4), std::invalid_argument);
}

// The implicit diffusion on the paper's cell mesh (above the parallel thresholds), anchored on
// its outer faces and moving, at dt = 1e-9 s (about 8 times the director's explicit limit on
// it): the director bit for bit the same on 1, 2 and 3 threads (the solve split by owner
// computes, its dot products summed in fixed node blocks: the same on any team; 3 threads are
// more parts than this machine's cores), |h| bounded (diffusion and rotation do not amplify
// it) and the held nodes on the unit normals.
TEST(Nematic, ImplicitDiffusionIsTheSameOnOneTwoAndThreeThreads) {
  const Mesh<3> mesh = make_ball<3>({5.0 * micron, 10, 5, 0.358, 1.0}, Vec<3>::Zero());
  const auto one = paper_cell_steps(mesh, 1, 1e-9, true);
  EXPECT_GT(one.diffusion_iterations, 0);
  for (const int threads : {2, 3}) {
    const auto many = paper_cell_steps(mesh, threads, 1e-9, true);
    EXPECT_TRUE(bitwise_equal(one.director, many.director)) << threads << " threads";
    EXPECT_TRUE(bitwise_equal(one.forces, many.forces)) << threads << " threads";
    EXPECT_EQ(one.diffusion_iterations, many.diffusion_iterations) << threads << " threads";
  }
  for (int n = 0; n < mesh.node_count(); ++n) {
    // The radial unit start: 1e-6 allows the Landau and flow terms over the 3 ns.
    EXPECT_LE(one.director[n].norm(), 1.0 + 1e-6) << "node " << n;
    if (one.held[n]) {
      EXPECT_NEAR(one.director[n].norm(), 1.0, 1e-12) << "held node " << n;
    }
  }
}

// The implicit step's order on a jittered director in a box of cubes under the shear flow
// v = (b z^2 / L, 0, 0) (a spin that differs from node to node: a uniform one commutes with K
// and the two orders agree), at most 2 b dt = 0.5, at 200 times the explicit diffusion limit.
// The nodal velocity gradient is the mean of the adjacent elements' centre values, here the
// chord slopes of v_x over the layers below and above the node. The director after
// advance() solves (M + dt gamma K) y = M R h*, h* = h^n + dt r_0(h^n, l), R the Cayley rotation
// by the spin (the rotation inside the solve, as the twin's term; applied after it the
// node-to-node differences of R reach s = eta K h / M undamped, reference/numerics.md). M and
// K y from the public free-energy gradient: on a constant field K h = 0, so the gradient there
// is M times the Landau-Ginzburg force. Tolerance: the residual is at most the conjugate
// gradients' stop kDiffusionTolerance |M R h*|, 1 % above it for the round-off between the
// solver's recurrence residual and this recomputed one; the same residual with R h* replaced by
// h* must be far above the stop (1e3 times), so the check sees the order.
TEST(Nematic, ImplicitStepRotatesBeforeTheDiffusionSolve) {
  std::array<int, 3> cells;
  cells.fill(4);
  const double side = 2.0 * micron;
  const Mesh<3> mesh = make_box<3>(Vec<3>::Zero(), Vec<3>::Constant(side), cells);
  const NematicParams c = paper_constants();
  SystemState<3> state = single_body(mesh);
  const auto h0 = jittered<3>(std::vector<Vec<3>>(mesh.nodes.size(), Vec<3>(0.6, 0.0, 0.8)), 0.2, 11u);
  NematicTerm<3> explicit_term(0, mesh, {}, c, h0);
  const double limit = explicit_term.step_limits(state)[0].dt;
  const double dt = 200.0 * limit;
  const double shear = 0.25 / dt;  // 1/s: b
  const auto flow = [&](double z) { return shear * z * z / side; };
  for (int n = 0; n < mesh.node_count(); ++n) state.bodies[0].v[n] = Vec<3>(flow(mesh.nodes[n][2]), 0.0, 0.0);
  const double layer = side / cells[2];
  NematicTerm<3> term(0, mesh, {}, c, h0);
  term.set_implicit_diffusion(true);
  BodyForces<3> forces = fixtures::zero_forces(state);
  term.add_forces(state, forces);  // the velocity gradient and the operators of x^n that advance() uses
  term.advance(state, dt);
  const std::vector<Vec<3>> y = term.director();
  const std::vector<Vec<3>> half(mesh.nodes.size(), Vec<3>(0.5, 0.0, 0.0));
  const std::vector<Vec<3>> mass_probe = term.director_free_energy_gradient(state.bodies[0].x, half);
  const std::vector<Vec<3>> gradient = term.director_free_energy_gradient(state.bodies[0].x, y);
  const double probe_force = landau_ginzburg_force<3>(half[0], c.epsilon)[0];
  double residual = 0.0, unrotated_residual = 0.0, rhs = 0.0;
  for (int n = 0; n < mesh.node_count(); ++n) {
    const double z = mesh.nodes[n][2];
    const long k = std::lround(z / layer);
    double slopes = 0.0;
    int count = 0;
    if (k > 0) slopes += (flow(z) - flow(z - layer)) / layer, ++count;
    if (k < cells[2]) slopes += (flow(z + layer) - flow(z)) / layer, ++count;
    Eigen::Matrix3d l = Eigen::Matrix3d::Zero();
    l(0, 2) = slopes / count;  // dv_x / dz at the node
    const Eigen::Matrix3d rotation = cayley_rotation<3>(0.5 * (l - l.transpose()), dt);
    const double mass = mass_probe[n][0] / probe_force;
    const Vec<3> predicted = h0[n] + dt * director_rate_without_spin<3>(h0[n], Vec<3>::Zero(), l, c);
    const Vec<3> stiffness = gradient[n] - mass * landau_ginzburg_force<3>(y[n], c.epsilon);  // (K y)_n
    residual += (mass * (y[n] - rotation * predicted) + dt * c.gamma * stiffness).squaredNorm();
    unrotated_residual += (mass * (y[n] - predicted) + dt * c.gamma * stiffness).squaredNorm();
    rhs += (mass * (rotation * predicted)).squaredNorm();
  }
  residual = std::sqrt(residual);
  unrotated_residual = std::sqrt(unrotated_residual);
  rhs = std::sqrt(rhs);
  EXPECT_GT(term.last_diffusion_iterations(), 0);
  EXPECT_LE(residual, 1.01 * NematicTerm<3>::kDiffusionTolerance * rhs);
  EXPECT_GT(unrotated_residual, 1e3 * NematicTerm<3>::kDiffusionTolerance * rhs);
}

// Why the 3D cos(theta-bar) does not shrink with h (studies/fig12_mesh.toml): the molecular field
// s = -eta lap(h) takes the lumped Laplacian -(K h)_a / M_a, consistent at the cube-sphere's
// regular nodes (eight elements around them) and not at the irregular ones, the six-element nodes
// on the rays of the core cube's twelve edges out through the shell. On h = (x^2, y z, 0) / R^2
// (lap h = (2, 0, 0) / R^2) at the nodes inside r < 0.8 R (away from the surface's one-sided
// rows), measured: regular nodes' largest relative error 0.169 (n = 10) -> 0.092 (n = 18), order
// 1.0 in h; irregular nodes' 0.708 -> 0.705 at every n (0.70 at n = 6 and 26 too). The checks:
// the regular error falls at least as h^0.8 between the meshes (h ratio 1.8), and the irregular
// one stays above 0.6 on both. If a change makes the irregular rows consistent, this test fails
// and paper/fig12_mesh/ should be measured again.
TEST(Nematic, LumpedLaplacianIsConsistentOnlyAtTheCubeSpheresRegularNodes) {
  const double radius = 5.0 * micron;
  const auto errors = [&](int core_cells) {
    const Mesh<3> mesh = make_ball<3>({radius, core_cells, core_cells / 2, 0.358, 1.0}, Vec<3>::Zero());
    std::vector<Vec<3>> h(mesh.nodes.size());
    for (std::size_t n = 0; n < h.size(); ++n) {
      const Vec<3>& p = mesh.nodes[n];
      h[n] = Vec<3>(p[0] * p[0], p[1] * p[2], 0.0) / (radius * radius);
    }
    NematicTerm<3> term(0, mesh, {}, paper_constants(), h);
    const std::vector<Vec<3>> laplacian = term.nodal_laplacian(mesh.nodes, h);
    std::vector<int> valence(mesh.nodes.size(), 0);
    for (const auto& element : mesh.elements) {
      for (const int node : element) ++valence[node];
    }
    const Vec<3> exact(2.0 / (radius * radius), 0.0, 0.0);
    std::array<double, 2> worst{0.0, 0.0};  // regular, irregular
    for (std::size_t n = 0; n < h.size(); ++n) {
      if (mesh.nodes[n].norm() > 0.8 * radius) continue;
      const double error = (laplacian[n] - exact).norm() / exact.norm();
      double& slot = worst[valence[n] == 8 ? 0 : 1];
      slot = std::max(slot, error);
    }
    return worst;
  };
  const auto coarse = errors(10);
  const auto fine = errors(18);
  EXPECT_GE(coarse[0] / fine[0], std::pow(1.8, 0.8));
  EXPECT_GT(coarse[1], 0.6);
  EXPECT_GT(fine[1], 0.6);
  record_measurement("regular_nodes_error_n10", coarse[0]);
  record_measurement("regular_nodes_error_n18", fine[0]);
  record_measurement("irregular_nodes_error_n10", coarse[1]);
  record_measurement("irregular_nodes_error_n18", fine[1]);
}

// The calibrated 3D scene (studies/presets/paper-calibrated.toml) builds the term; its
// director_diffusion limit (each element's eigenvalue: 1.90e-10 s on the flat corner shell
// elements) stays above the printed dt = 1.25e-10 s and above the finite-difference estimate
// params reports (reference/calibration.md: 1.267e-10 s); a few integrator steps keep the
// energy balance closed with the term's work booked as external work.
TEST(Nematic, CalibratedSceneCarriesTheDirector) {
  // actin_on_time inside the few steps: the preset's 8 us lies after this t_end, which a study refuses.
  const auto study = load_study(std::string(CELLSPREAD_SOURCE_DIR) + "/studies/presets/paper-calibrated.toml",
                                {"time.t_end=1e-9", "interface.actin_on_time=0"});
  ASSERT_TRUE(study.parameters.nematic.enabled);
  ASSERT_EQ(study.parameters.mesh.dim, 3);
  Scene<3> scene = build_scene<3>(study.parameters);
  ASSERT_NE(scene.nematic, nullptr);
  const auto limits = scene.nematic->step_limits(scene.state);
  ASSERT_EQ(limits[0].mechanism, "director_diffusion");
  EXPECT_GT(limits[0].dt, 1.267e-10);
  EXPECT_GT(limits[0].dt, study.parameters.time.dt);
  IntegratorOptions options;
  options.fixed_dt = study.parameters.time.dt;
  LeapfrogIntegrator<3> integrator(scene.state, scene.terms, options);
  integrator.prepare();
  integrator.start();
  for (int n = 0; n < 5; ++n) integrator.step();
  const EnergyLedger& ledger = integrator.energies();
  EXPECT_LE(std::fabs(ledger.residual), 1e-6 * ledger.scale);
  const auto fields = scene.nematic->element_fields(scene.state);
  EXPECT_EQ(fields.orientation_order.size(), 4000u);
}

// The whole paper scene with every term on (director, tensions with the actin switch on,
// adhesion, both bulk kernels): positions, velocities, director and ledger after a few
// integrator steps are bitwise the same on 1 and 2 threads.
TEST(Nematic, CalibratedSceneStepsAreBitwiseEqualForOneAndTwoThreads) {
  const auto study = load_study(std::string(CELLSPREAD_SOURCE_DIR) + "/studies/presets/paper-calibrated.toml",
                                {"time.t_end=1e-9", "interface.actin_on_time=0"});
  struct Result {
    std::vector<std::vector<Vec<3>>> x, v;
    std::vector<Vec<3>> director;
    double kinetic, stored, residual;
  };
  const auto run = [&](int threads) {
    const int previous = omp_get_max_threads();
    omp_set_num_threads(threads);
    Scene<3> scene = build_scene<3>(study.parameters);
    IntegratorOptions options;
    options.fixed_dt = study.parameters.time.dt;
    LeapfrogIntegrator<3> integrator(scene.state, scene.terms, options);
    integrator.initialize();
    for (int n = 0; n < 6; ++n) integrator.step();
    Result result;
    for (const auto& body : scene.state.bodies) {
      result.x.push_back(body.x);
      result.v.push_back(body.v);
    }
    result.director = scene.nematic->director();
    result.kinetic = integrator.energies().kinetic;
    result.stored = integrator.energies().stored;
    result.residual = integrator.energies().residual;
    omp_set_num_threads(previous);
    return result;
  };
  const Result one = run(1);
  const Result two = run(2);
  ASSERT_EQ(one.x.size(), two.x.size());
  for (std::size_t b = 0; b < one.x.size(); ++b) {
    EXPECT_TRUE(bitwise_equal(one.x[b], two.x[b])) << "positions of body " << b;
    EXPECT_TRUE(bitwise_equal(one.v[b], two.v[b])) << "velocities of body " << b;
  }
  EXPECT_TRUE(bitwise_equal(one.director, two.director));
  EXPECT_EQ(std::memcmp(&one.kinetic, &two.kinetic, sizeof(double)), 0);
  EXPECT_EQ(std::memcmp(&one.stored, &two.stored, sizeof(double)), 0);
  EXPECT_EQ(std::memcmp(&one.residual, &two.residual, sizeof(double)), 0);
}

}  // namespace
}  // namespace cellspread
