// Surface elasticity and surface viscosity (core/substrate/surface_elasticity_term.hpp,
// Eq. 33-41): forces against central differences of the energy (and of the Rayleigh function),
// rigid motions, the analytic surface stress of a uniformly stretched flat surface, the
// viscous power against the dissipation rate, the critical steps against the largest
// eigenvalues of the discrete operators, bad input, and build_scene's default.

#include "cell/fluid_law.hpp"
#include "cell/fluid_term.hpp"
#include "helpers/bodies.hpp"
#include "mesh/box.hpp"
#include "mesh/generators.hpp"
#include "params/parameters.hpp"
#include "params/schema.hpp"
#include "scene/dynamics.hpp"
#include "substrate/elastic_term.hpp"
#include "substrate/surface_elasticity_term.hpp"
#include "substrate/svk_law.hpp"

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numbers>
#include <random>
#include <stdexcept>
#include <vector>

namespace cellspread {
namespace {

using fixtures::body_at_rest;
using fixtures::zero_forces;

constexpr double micron = 1e-6;

/// Surface Lame constants of the order of the paper's tensions (N/m), a surface viscosity
/// (N s/m) of the cell's bulk viscosity times a micron.
SurfaceElasticityParams elastic_params() { return {0.3, 0.2, 0.0, 2}; }
SurfaceElasticityParams viscous_params() { return {0.0, 0.0, 1.0e-8, 2}; }

/// Body 0: a cell of radius 5 um with random velocities up to 1 um/s; body 1: a substrate slab
/// whose reference top is jittered by 0.1 um (not flat) and whose current nodes are moved by up
/// to `jitter` more (surface strains of a few percent for jitter 0.1 um on ~3 um faces).
/// Lumped masses from the bulk terms (water-like densities), as build_scene sets them.
template <int dim>
SystemState<dim> random_scene(double jitter, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> noise(-1.0, 1.0);
  Vec<dim> center = Vec<dim>::Zero();
  center[dim - 1] = 9.0 * micron;
  Mesh<dim> cell = make_ball<dim>(BallSpec{5.0 * micron, 3, 2, 0.4, 1.0}, center);
  Mesh<dim> slab = make_substrate<dim>(SlabSpec{15.0 * micron, 3.0 * micron, 4, 2, 1, 0.4, 1.0});
  for (const int node : slab.node_sets.at("top")) {
    for (int d = 0; d < dim; ++d) slab.nodes[node][d] += 0.1 * micron * noise(rng);
  }
  const std::vector<double> cell_mass =
      CellFluidTerm<dim>(0, cell, CellFluid{2.2e8, 1e-2}, 1.0e3, 0.1).lumped_masses();
  const std::vector<double> slab_mass =
      SubstrateElasticTerm<dim>(1, slab, svk_from_young_poisson(2.2e5, 0.3), 1.0e3).lumped_masses();
  SystemState<dim> state;
  state.bodies.push_back(body_at_rest<dim>("cell", cell, cell_mass));
  state.bodies.push_back(body_at_rest<dim>("substrate", slab, slab_mass));
  for (Vec<dim>& v : state.bodies[0].v) {
    for (int d = 0; d < dim; ++d) v[d] = 1.0 * micron * noise(rng);
  }
  for (Vec<dim>& x : state.bodies[1].x) {
    for (int d = 0; d < dim; ++d) x[d] += jitter * noise(rng);
  }
  return state;
}

template <int dim>
SurfaceElasticityTerm<dim> term_for(const SystemState<dim>& state, const SurfaceElasticityParams& params) {
  return SurfaceElasticityTerm<dim>(params, 1, state.bodies[1].reference, 0,
                                    state.bodies[0].reference.face_sets.at("outer"));
}

template <int dim>
double largest_force(const BodyForces<dim>& forces) {
  double largest = 0.0;
  for (const auto& body : forces) {
    for (const Vec<dim>& f : body) largest = std::max(largest, f.cwiseAbs().maxCoeff());
  }
  return largest;
}

template <int dim>
Eigen::Matrix<double, dim, dim> random_rotation(std::mt19937& rng) {
  std::uniform_real_distribution<double> angle(-3.0, 3.0);
  if constexpr (dim == 2) {
    return Eigen::Rotation2Dd(angle(rng)).toRotationMatrix();
  } else {
    return Eigen::AngleAxisd(angle(rng), Vec<3>(0.3, -0.5, 0.8).normalized()).toRotationMatrix();
  }
}

// ---------------------------------------------------------------------------------------------
// Surface elasticity

template <int dim>
void check_elastic_gradient(unsigned seed) {
  SystemState<dim> state = random_scene<dim>(0.1 * micron, seed);
  SurfaceElasticityTerm<dim> term = term_for(state, elastic_params());
  BodyForces<dim> forces = zero_forces(state);
  term.add_forces(state, forces);
  const double scale = largest_force(forces);
  ASSERT_GT(scale, 0.0);
  for (const Vec<dim>& f : forces[0]) EXPECT_EQ(f.norm(), 0.0) << "the elastic part acts on the substrate only";
  // Step 1e-6 of the faces' ~3 um: truncation (eps / l)^2 ~ 1e-13 and round-off
  // 1e-16 E / eps ~ 1e-16 (faces x strain) l / eps ~ 1e-9 of a nodal force, both far below the
  // 1e-6 tolerance (the energy is smooth: a polynomial in the nodal positions).
  const double eps = 1e-6 * micron;
  double worst = 0.0;
  BodyState<dim>& substrate = state.bodies[1];
  for (std::size_t i = 0; i < substrate.x.size(); ++i) {
    for (int d = 0; d < dim; ++d) {
      const double saved = substrate.x[i][d];
      substrate.x[i][d] = saved + eps;
      const double plus = term.energy(state).stored;
      substrate.x[i][d] = saved - eps;
      const double minus = term.energy(state).stored;
      substrate.x[i][d] = saved;
      const double fd = -(plus - minus) / (2.0 * eps);
      EXPECT_NEAR(forces[1][i][d], fd, 1e-6 * scale) << "node " << i << " component " << d;
      worst = std::max(worst, std::fabs(forces[1][i][d] - fd) / scale);
    }
  }
  std::printf("surface elasticity %dD: largest |f + dE/dx| / max|f| = %.2e\n", dim, worst);
}

TEST(SurfaceElasticity, ForcesAreMinusEnergyGradient2D) {
  check_elastic_gradient<2>(3);
  check_elastic_gradient<2>(4);
}

TEST(SurfaceElasticity, ForcesAreMinusEnergyGradient3D) {
  check_elastic_gradient<3>(5);
  check_elastic_gradient<3>(6);
}

template <int dim>
void check_elastic_rigid_motion() {
  SystemState<dim> state = random_scene<dim>(0.0, 7);
  SurfaceElasticityTerm<dim> term = term_for(state, elastic_params());
  const double modulus = elastic_params().lame_lambda + 2.0 * elastic_params().lame_mu;
  const double length = 15.0 * micron;  // the slab's radius
  std::mt19937 rng(8);
  const Eigen::Matrix<double, dim, dim> rotation = random_rotation<dim>(rng);
  const Vec<dim> shift = Vec<dim>::Constant(2.0 * micron);
  // A strain of 1e-3 stores ~modulus 1e-6 A J: the reference for "nothing", round-off being
  // strains ~1e-15, energies ~modulus 1e-30 A and forces ~modulus 1e-15 (x length in 3D).
  const double area = dim == 2 ? 2.0 * length : 3.2 * length * length;
  const double force_scale = dim == 2 ? modulus : modulus * length;
  for (const bool rotate : {false, true}) {
    BodyState<dim>& substrate = state.bodies[1];
    using Matrix = Eigen::Matrix<double, dim, dim>;
    const Matrix map = rotate ? rotation : Matrix(Matrix::Identity());
    for (std::size_t i = 0; i < substrate.x.size(); ++i) substrate.x[i] = map * substrate.reference.nodes[i] + shift;
    EXPECT_LE(std::fabs(term.energy(state).stored), 1e-20 * modulus * area) << (rotate ? "rotation" : "translation");
    BodyForces<dim> forces = zero_forces(state);
    term.add_forces(state, forces);
    EXPECT_LE(largest_force(forces), 1e-12 * force_scale) << (rotate ? "rotation" : "translation");
  }
}

TEST(SurfaceElasticity, RigidTranslationAndRotationCostNothing2D) { check_elastic_rigid_motion<2>(); }
TEST(SurfaceElasticity, RigidTranslationAndRotationCostNothing3D) { check_elastic_rigid_motion<3>(); }

/// A flat top (z = 0) of a box of side L, stretched uniformly by s along every horizontal axis.
/// Analytic, with E = (s^2 - 1) / 2 in every surface direction:
///   2D (a line, plane strain): S = (lambda + 2 mu) E, Cauchy line stress sigma = s S (J_S = s),
///                              energy L (lambda / 2 + mu) E^2;
///   3D (equibiaxial):          S = 2 (lambda + mu) E, sigma = S (F S F^T / J_S, J_S = s^2),
///                              energy L^2 2 (lambda + mu) E^2.
/// The nodes on the edge x = s L carry -sigma times the current edge length (1 in 2D) in x;
/// every node off the edges carries nothing.
template <int dim>
void check_uniform_stretch(double stretch) {
  const double side = 8.0 * micron;
  Vec<dim> lower = Vec<dim>::Constant(0.0);
  Vec<dim> upper = Vec<dim>::Constant(side);
  lower[dim - 1] = -2.0 * micron;
  upper[dim - 1] = 0.0;
  std::array<int, dim> cells;
  cells.fill(4);
  cells[dim - 1] = 1;
  Mesh<dim> box = make_box<dim>(lower, upper, cells);
  box.face_sets["top"] = box.face_sets.at(dim == 2 ? "y+" : "z+");
  SystemState<dim> state;
  state.bodies.push_back(body_at_rest<dim>("substrate", box, 1.0));
  const SurfaceElasticityParams params = elastic_params();
  SurfaceElasticityTerm<dim> term(params, 0, box, -1, {});
  for (Vec<dim>& x : state.bodies[0].x) x.template head<dim - 1>() *= stretch;

  const double strain = 0.5 * (stretch * stretch - 1.0);
  const double lambda = params.lame_lambda, mu = params.lame_mu;
  const double piola2 = dim == 2 ? (lambda + 2.0 * mu) * strain : 2.0 * (lambda + mu) * strain;
  const double cauchy = dim == 2 ? stretch * piola2 : piola2;
  const double edge = dim == 2 ? 1.0 : stretch * side;
  const double energy = dim == 2 ? side * (0.5 * lambda + mu) * strain * strain
                                 : side * side * 2.0 * (lambda + mu) * strain * strain;
  // Uniform fields are integrated exactly by any Gauss rule: only round-off (~1e-15 relative
  // per operation, a few hundred operations) separates the sums from the analytic values.
  EXPECT_NEAR(term.energy(state).stored, energy, 1e-12 * energy);
  BodyForces<dim> forces = zero_forces(state);
  term.add_forces(state, forces);
  double edge_force = 0.0;
  const double force_scale = std::fabs(cauchy) * edge;
  for (std::size_t i = 0; i < box.nodes.size(); ++i) {
    const Vec<dim>& reference = box.nodes[i];
    if (reference[dim - 1] != 0.0) {
      EXPECT_EQ(forces[0][i].norm(), 0.0) << "node " << i << " is not on the top";
      continue;
    }
    const bool on_right = reference[0] == side;
    bool on_boundary = on_right || reference[0] == 0.0;
    if constexpr (dim == 3) on_boundary = on_boundary || reference[1] == 0.0 || reference[1] == side;
    if (on_right) edge_force += forces[0][i][0];
    if (!on_boundary) {
      EXPECT_LE(forces[0][i].norm(), 1e-12 * force_scale) << "interior node " << i;
    }
    EXPECT_LE(std::fabs(forces[0][i][dim - 1]), 1e-12 * force_scale) << "a flat surface pulls in its plane";
  }
  EXPECT_NEAR(edge_force, -cauchy * edge, 1e-12 * force_scale);
  std::printf("uniform stretch %dD s = %.2f: surface stress %.6e N/m, edge force %.6e (analytic %.6e)\n", dim,
              stretch, cauchy, edge_force, -cauchy * edge);
}

TEST(SurfaceElasticity, UniformStretchGivesTheAnalyticSurfaceStress2D) {
  check_uniform_stretch<2>(1.1);
  check_uniform_stretch<2>(0.95);
}

TEST(SurfaceElasticity, UniformBiaxialStretchGivesTheAnalyticSurfaceStress3D) {
  check_uniform_stretch<3>(1.1);
  check_uniform_stretch<3>(0.95);
}

TEST(SurfaceElasticity, PointFunctionsReduceToTheSmallStrainForm) {
  // A small in-plane strain eps on an orthonormal reference (M0 = I): E = eps + eps^2 / 2 and
  // S -> lambda tr(eps) I + 2 mu eps (Eq. 37's lambda^S, mu^S part) up to O(eps^2).
  const SurfaceElasticityParams params = elastic_params();
  SurfaceTensor<3> eps;
  eps << 1e-6, 3e-7, 3e-7, -2e-6;
  const SurfaceTensor<3> deformation = SurfaceTensor<3>::Identity() + eps;
  const SurfaceTensor<3> metric = deformation.transpose() * deformation;
  const SurfaceTensor<3> strain = surface_green_lagrange<3>(SurfaceTensor<3>::Identity(), metric);
  const SurfaceTensor<3> stress = gurtin_murdoch_second_piola<3>(params, SurfaceTensor<3>::Identity(), strain);
  const SurfaceTensor<3> linear =
      params.lame_lambda * eps.trace() * SurfaceTensor<3>::Identity() + 2.0 * params.lame_mu * eps;
  // The difference is second order, (1e-6)^2 relative to stresses ~1e-6 N/m.
  EXPECT_LE((stress - linear).cwiseAbs().maxCoeff(), 1e-11);
  const double energy = 0.5 * params.lame_lambda * eps.trace() * eps.trace() + params.lame_mu * (eps * eps).trace();
  EXPECT_NEAR(gurtin_murdoch_energy<3>(params, strain), energy, 1e-5 * energy);
}

// ---------------------------------------------------------------------------------------------
// Surface viscosity

template <int dim>
void check_viscous_power_and_gradient(unsigned seed) {
  SystemState<dim> state = random_scene<dim>(0.0, seed);
  // Move the cell's nodes too: the surface is not the generator's.
  std::mt19937 rng(seed + 100);
  std::uniform_real_distribution<double> noise(-0.1 * micron, 0.1 * micron);
  for (Vec<dim>& x : state.bodies[0].x) {
    for (int d = 0; d < dim; ++d) x[d] += noise(rng);
  }
  SurfaceElasticityTerm<dim> term = term_for(state, viscous_params());
  BodyForces<dim> forces = zero_forces(state);
  term.add_forces(state, forces);
  for (const Vec<dim>& f : forces[1]) EXPECT_EQ(f.norm(), 0.0) << "the viscous part acts on the cell only";
  const TermEnergy energy = term.energy(state);
  EXPECT_EQ(energy.stored, 0.0);
  ASSERT_GT(energy.dissipation_rate, 0.0);
  double power = 0.0;
  for (std::size_t i = 0; i < forces[0].size(); ++i) power += forces[0][i].dot(state.bodies[0].v[i]);
  // Both are the same quadratic form summed in different orders: round-off, ~1e-15 relative
  // per term over a few hundred terms.
  EXPECT_NEAR(power, -energy.dissipation_rate, 1e-12 * energy.dissipation_rate);
  std::printf("surface viscosity %dD: sum f.v = %.9e W, -D = %.9e W, relative difference %.1e\n", dim, power,
              -energy.dissipation_rate, std::fabs(power + energy.dissipation_rate) / energy.dissipation_rate);

  // f = -dR/dv with R = D / 2. R is quadratic in v, so central differences are exact up to
  // round-off: 1e-16 R / eps ~ 1e-16 (faces) |v| / eps ~ 1e-12 of a force for eps = 1e-2 |v|.
  const double scale = largest_force(forces);
  const double eps = 1e-2 * micron;
  double worst = 0.0;
  BodyState<dim>& cell = state.bodies[0];
  for (std::size_t i = 0; i < cell.v.size(); ++i) {
    for (int d = 0; d < dim; ++d) {
      const double saved = cell.v[i][d];
      cell.v[i][d] = saved + eps;
      const double plus = 0.5 * term.energy(state).dissipation_rate;
      cell.v[i][d] = saved - eps;
      const double minus = 0.5 * term.energy(state).dissipation_rate;
      cell.v[i][d] = saved;
      const double fd = -(plus - minus) / (2.0 * eps);
      EXPECT_NEAR(forces[0][i][d], fd, 1e-8 * scale) << "node " << i << " component " << d;
      worst = std::max(worst, std::fabs(forces[0][i][d] - fd) / scale);
    }
  }
  std::printf("surface viscosity %dD: largest |f + dR/dv| / max|f| = %.2e\n", dim, worst);
}

TEST(SurfaceViscosity, PowerIsMinusDissipationAndForcesAreMinusRayleighGradient2D) {
  check_viscous_power_and_gradient<2>(9);
}

TEST(SurfaceViscosity, PowerIsMinusDissipationAndForcesAreMinusRayleighGradient3D) {
  check_viscous_power_and_gradient<3>(10);
}

template <int dim>
void check_viscous_rigid_motion() {
  SystemState<dim> state = random_scene<dim>(0.0, 11);
  SurfaceElasticityTerm<dim> term = term_for(state, viscous_params());
  std::mt19937 rng(12);
  std::uniform_real_distribution<double> noise(-1.0, 1.0);
  Eigen::Matrix<double, dim, dim> spin;  // rad/s, skew
  for (int r = 0; r < dim; ++r) {
    for (int c = 0; c < dim; ++c) spin(r, c) = noise(rng);
  }
  spin = 0.5 * (spin - spin.transpose()).eval();
  Vec<dim> drift;
  for (int d = 0; d < dim; ++d) drift[d] = 1e-6 * noise(rng);
  BodyState<dim>& cell = state.bodies[0];
  for (std::size_t i = 0; i < cell.x.size(); ++i) cell.v[i] = spin * cell.x[i] + drift;
  // A rate of deformation of |spin| would give forces ~mu_S |spin| h (3D; mu_S |spin| in 2D) and
  // D ~ mu_S |spin|^2 A; the projected d_S of a rigid rotation is round-off, ~1e-15 |spin|.
  const double rate = spin.norm();
  const double h = 1.0 * micron;
  const double force_scale = viscous_params().viscosity * rate * (dim == 2 ? 1.0 : h);
  BodyForces<dim> forces = zero_forces(state);
  term.add_forces(state, forces);
  EXPECT_LE(largest_force(forces), 1e-12 * force_scale);
  const double area = dim == 2 ? 2.0 * std::numbers::pi * 5.0 * micron : 4.0 * std::numbers::pi * 25.0 * micron * micron;
  EXPECT_LE(term.energy(state).dissipation_rate, 1e-24 * viscous_params().viscosity * rate * rate * area);
  // The unprojected rate sym(grad_S v) of Eq. 33 as printed would not vanish: a rotation about
  // an axis in the tangent plane has a normal-tangential part.
  const Vec<dim> normal = Vec<dim>::Unit(dim - 1);
  Eigen::Matrix<double, dim, dim> tilt = Eigen::Matrix<double, dim, dim>::Zero();
  tilt(0, dim - 1) = 1.0;
  tilt(dim - 1, 0) = -1.0;
  const Eigen::Matrix<double, dim, dim> projection =
      Eigen::Matrix<double, dim, dim>::Identity() - normal * normal.transpose();
  const Eigen::Matrix<double, dim, dim> surface_gradient = tilt * projection;
  EXPECT_GT((0.5 * (surface_gradient + surface_gradient.transpose())).norm(), 0.1);
  EXPECT_EQ(surface_rate_of_deformation<dim>(surface_gradient, normal).norm(), 0.0);
}

TEST(SurfaceViscosity, RigidRotationGivesNoForce2D) { check_viscous_rigid_motion<2>(); }
TEST(SurfaceViscosity, RigidRotationGivesNoForce3D) { check_viscous_rigid_motion<3>(); }

// ---------------------------------------------------------------------------------------------
// Critical steps against the discrete operators

/// The largest eigenvalue of M^-1/2 A M^-1/2 for the linear map `apply` (u -> A u) over one
/// body's nodes, by power iteration from a fixed random start.
template <int dim, class Apply>
double largest_eigenvalue(const std::vector<double>& mass, const Apply& apply) {
  const std::size_t n = mass.size();
  std::mt19937 rng(13);
  std::uniform_real_distribution<double> noise(-1.0, 1.0);
  std::vector<Vec<dim>> u(n);
  for (Vec<dim>& value : u) {
    for (int d = 0; d < dim; ++d) value[d] = noise(rng);
  }
  double eigenvalue = 0.0;
  for (int iteration = 0; iteration < 3000; ++iteration) {
    double norm = 0.0;
    for (const Vec<dim>& value : u) norm += value.squaredNorm();
    norm = std::sqrt(norm);
    std::vector<Vec<dim>> scaled(n);
    for (std::size_t i = 0; i < n; ++i) scaled[i] = u[i] / (norm * std::sqrt(mass[i]));
    const std::vector<Vec<dim>> image = apply(scaled);
    double rayleigh = 0.0;
    for (std::size_t i = 0; i < n; ++i) {
      const Vec<dim> next = image[i] / std::sqrt(mass[i]);
      rayleigh += next.dot(u[i] / norm);
      u[i] = next;
    }
    eigenvalue = rayleigh;
  }
  return eigenvalue;
}

template <int dim>
void check_critical_steps() {
  SystemState<dim> state = random_scene<dim>(0.0, 14);
  SurfaceElasticityParams params = elastic_params();
  params.viscosity = viscous_params().viscosity;
  SurfaceElasticityTerm<dim> term = term_for(state, params);
  const std::vector<StepLimit> limits = term.step_limits(state);
  ASSERT_EQ(limits.size(), 2u);
  EXPECT_EQ(limits[0].mechanism, "surface_elastic_wave");
  EXPECT_EQ(limits[1].mechanism, "surface_viscous");

  // Elastic: the stiffness at the (unstrained) reference, K u = -(f(X + e u) - f(X - e u)) / 2e
  // (the forces are smooth: e = 1e-4 um leaves a relative truncation of 1e-8); central
  // differences are stable up to dt = 2 / sqrt(lambda_max(M^-1 K)).
  // The direction is scaled so that its largest nodal displacement is that 1e-4 um.
  const auto stiffness = [&](const std::vector<Vec<dim>>& u) {
    double largest = 0.0;
    for (const Vec<dim>& value : u) largest = std::max(largest, value.norm());
    const double step = 1e-4 * micron / largest;
    SystemState<dim> shifted = state;
    std::vector<Vec<dim>> image(u.size(), Vec<dim>::Zero());
    for (const double sign : {1.0, -1.0}) {
      for (std::size_t i = 0; i < u.size(); ++i) shifted.bodies[1].x[i] = state.bodies[1].x[i] + sign * step * u[i];
      BodyForces<dim> forces = zero_forces(shifted);
      term.add_forces(shifted, forces);
      for (std::size_t i = 0; i < u.size(); ++i) image[i] -= sign * forces[1][i] / (2.0 * step);
    }
    return image;
  };
  const double elastic_eigenvalue = largest_eigenvalue<dim>(state.bodies[1].mass, stiffness);
  const double elastic_exact = 2.0 / std::sqrt(elastic_eigenvalue);
  // Viscous: forward Euler on M dv/dt = -C v is stable up to dt = 2 / lambda_max(M^-1 C).
  const auto damping = [&](const std::vector<Vec<dim>>& u) {
    SystemState<dim> moving = state;
    moving.bodies[0].v = u;
    BodyForces<dim> forces = zero_forces(moving);
    term.add_forces(moving, forces);
    for (Vec<dim>& f : forces[0]) f = -f;
    return forces[0];
  };
  const double viscous_eigenvalue = largest_eigenvalue<dim>(state.bodies[0].mass, damping);
  const double viscous_exact = 2.0 / viscous_eigenvalue;
  std::printf("critical steps %dD: elastic %.3e s (operator %.3e s, ratio %.2f), viscous %.3e s (operator %.3e s, "
              "ratio %.2f)\n",
              dim, limits[0].dt, elastic_exact, limits[0].dt / elastic_exact, limits[1].dt, viscous_exact,
              limits[1].dt / viscous_exact);
  // The estimates must be stable (<= the operator's limit; the power iteration converges from
  // below in eigenvalue, so its step is an upper bound only approximately: 3000 iterations on a
  // few hundred unknowns leave well under a percent) and not wastefully small (> 1/4 of it).
  EXPECT_LE(limits[0].dt, elastic_exact);
  EXPECT_GT(limits[0].dt, 0.25 * elastic_exact);
  EXPECT_LE(limits[1].dt, viscous_exact);
  EXPECT_GT(limits[1].dt, 0.25 * viscous_exact);
}

TEST(SurfaceElasticity, CriticalStepsAreBelowTheDiscreteOperatorsLimits2D) { check_critical_steps<2>(); }
TEST(SurfaceElasticity, CriticalStepsAreBelowTheDiscreteOperatorsLimits3D) { check_critical_steps<3>(); }

// ---------------------------------------------------------------------------------------------
// Input and scene

TEST(SurfaceElasticity, RefusesBadInput) {
  const SystemState<2> state = random_scene<2>(0.0, 15);
  const auto build = [&](const SurfaceElasticityParams& params) { (void)term_for(state, params); };
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  for (const SurfaceElasticityParams bad : {SurfaceElasticityParams{-0.1, 0.2, 0.0, 2},
                                            SurfaceElasticityParams{0.1, -0.2, 0.0, 2},
                                            SurfaceElasticityParams{0.0, 0.0, -1e-8, 2},
                                            SurfaceElasticityParams{nan, 0.2, 0.0, 2},
                                            SurfaceElasticityParams{0.1, inf, 0.0, 2},
                                            SurfaceElasticityParams{0.0, 0.0, nan, 2},
                                            SurfaceElasticityParams{0.1, 0.2, 0.0, 0},
                                            SurfaceElasticityParams{0.1, 0.2, 0.0, 5},
                                            SurfaceElasticityParams{0.0, 0.0, 0.0, 2}}) {
    EXPECT_THROW(build(bad), std::invalid_argument)
        << bad.lame_lambda << " " << bad.lame_mu << " " << bad.viscosity << " " << bad.quadrature_order;
  }
  // Surface Lame constants without a substrate, a viscosity without cell faces.
  EXPECT_THROW((SurfaceElasticityTerm<2>(elastic_params(), -1, Mesh<2>{}, 0, state.bodies[0].reference.face_sets.at("outer"))),
               std::invalid_argument);
  EXPECT_THROW((SurfaceElasticityTerm<2>(viscous_params(), 1, state.bodies[1].reference, 0, {})), std::invalid_argument);
  // A state whose substrate is smaller than the faces say.
  SurfaceElasticityTerm<2> term = term_for(state, elastic_params());
  SystemState<2> cut = state;
  cut.bodies[1].x.resize(3);
  EXPECT_THROW(term.energy(cut), std::invalid_argument);
}

TEST(SurfaceElasticity, ParametersAreBoundWithUnits) {
  for (const auto& [name, unit] : {std::pair{"substrate.surface_lame_lambda", "N/m"},
                                   std::pair{"substrate.surface_lame_mu", "N/m"},
                                   std::pair{"interface.surface_viscosity", "Pa s m"}}) {
    const ParameterInfo* info = find_parameter(name);
    ASSERT_NE(info, nullptr) << name;
    EXPECT_EQ(info->unit, unit) << name;
    EXPECT_FALSE(info->range.contains(-1e-3)) << name << " must refuse negative values";
    EXPECT_EQ(std::get<double>(info->get(Parameters{})), 0.0) << name << " defaults to 0 (not printed)";
  }
}

template <int dim>
bool has_surface_term(const Scene<dim>& scene) {
  return std::any_of(scene.terms.begin(), scene.terms.end(),
                     [](const auto& term) { return term->name() == "surface_elasticity"; });
}

TEST(SurfaceElasticity, BuildSceneAddsTheTermOnlyForNonZeroConstants) {
  Parameters p;
  p.mesh.dim = 2;
  p.mesh.cell_core_cells = 4;
  p.mesh.cell_shell_layers = 2;
  p.mesh.substrate_core_cells = 6;
  p.mesh.substrate_ring_layers = 2;
  p.mesh.substrate_layers = 2;
  {
    const Scene<2> scene = build_scene<2>(p);
    EXPECT_FALSE(has_surface_term(scene)) << "default runs must stay unchanged";
  }
  p.substrate.surface_lame_mu = 0.1;
  {
    const Scene<2> scene = build_scene<2>(p);
    ASSERT_TRUE(has_surface_term(scene));
    const auto& term = *std::find_if(scene.terms.begin(), scene.terms.end(),
                                     [](const auto& t) { return t->name() == "surface_elasticity"; });
    EXPECT_EQ(term->step_limits(scene.state).size(), 1u);
  }
  p.interface.surface_viscosity = 1e-8;
  {
    const Scene<2> scene = build_scene<2>(p);
    const auto& term = *std::find_if(scene.terms.begin(), scene.terms.end(),
                                     [](const auto& t) { return t->name() == "surface_elasticity"; });
    const std::vector<StepLimit> limits = term->step_limits(scene.state);
    ASSERT_EQ(limits.size(), 2u);
    std::printf("build_scene 2D: surface_elastic_wave %.3e s, surface_viscous %.3e s\n", limits[0].dt, limits[1].dt);
  }
}

}  // namespace
}  // namespace cellspread
