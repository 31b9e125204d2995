// The cell fluid on an axisymmetric meridional mesh (cell/axisymmetric_fluid_term.hpp): the
// volumetric forces against central differences of the stored energy, the viscosity's
// linearity, symmetry, dissipation and patch tests (with the hoop rate), a homogeneous stretch,
// the revolved masses, the implicit operator's diagonal and tangent, the implicit split, and the
// viscous limit against the assembled operator's largest eigenvalue.

#include "helpers/measurement.hpp"
#include "cell/axisymmetric_fluid_term.hpp"
#include "mesh/box.hpp"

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

// The paper's cell (kappa = 2.2e8 Pa, mu = 1e-2 Pa s, rho = 1e3 kg/m^3) on a cell-sized rectangle.
constexpr CellFluid kFluid{2.2e8, 1.0e-2};
constexpr double kDensity = 1.0e3;
constexpr double kRadius = 3.0e-6;  // a, m: r in [0, a]
constexpr double kHeight = 2.0e-6;  // b, m: z in [0, b]
constexpr int kCellsR = 4, kCellsZ = 3;
constexpr double kSpacing = 0.6e-6;  // m, about the elements' size


/// Where a node of the box sits: on the axis r = 0, on the rest of the boundary, or inside.
struct NodeKind {
  bool axis;
  bool interior;  ///< not on r = a, z = 0 or z = b (axis nodes between the ends count)
};

NodeKind kind_of(int node) {
  const int i = node % (kCellsR + 1), j = node / (kCellsR + 1);
  return {i == 0, i < kCellsR && j > 0 && j < kCellsZ};
}

/// The rectangle r in [0, a], z in [0, b] with its interior nodes moved at random by up to 0.15
/// of the spacing and the axis nodes between the ends moved along the axis only (they stay at
/// r = 0); the outer boundary stays the rectangle, so the revolved volume is pi a^2 b.
Mesh<2> meridional_mesh(unsigned seed) {
  Mesh<2> mesh = make_box<2>(Vec<2>(0.0, 0.0), Vec<2>(kRadius, kHeight), {kCellsR, kCellsZ});
  std::mt19937 random(seed);
  std::uniform_real_distribution<double> jitter(-0.15 * kSpacing, 0.15 * kSpacing);
  for (int n = 0; n < mesh.node_count(); ++n) {
    const NodeKind kind = kind_of(n);
    if (!kind.interior) continue;
    const double dr = jitter(random), dz = jitter(random);
    if (!kind.axis) mesh.nodes[n][0] += dr;
    mesh.nodes[n][1] += dz;
  }
  return mesh;
}

/// `base` moved at random by up to `amplitude` per component, the axis nodes' r kept at 0.
std::vector<Vec<2>> jittered_positions(const std::vector<Vec<2>>& base, double amplitude, unsigned seed) {
  std::mt19937 random(seed);
  std::uniform_real_distribution<double> jitter(-amplitude, amplitude);
  std::vector<Vec<2>> x = base;
  for (std::size_t n = 0; n < x.size(); ++n) {
    const double dr = jitter(random), dz = jitter(random);
    if (x[n][0] != 0.0) x[n][0] += dr;
    x[n][1] += dz;
  }
  return x;
}

/// A random velocity field with v_r = 0 on the axis (as the scene holds it).
std::vector<Vec<2>> random_velocities(const std::vector<Vec<2>>& x, double amplitude, unsigned seed) {
  std::mt19937 random(seed);
  std::uniform_real_distribution<double> component(-amplitude, amplitude);
  std::vector<Vec<2>> v(x.size());
  for (std::size_t n = 0; n < x.size(); ++n) {
    v[n] = Vec<2>(component(random), component(random));
    if (x[n][0] == 0.0) v[n][0] = 0.0;
  }
  return v;
}

/// One body at (x, v) on `reference`, its axis nodes held radially.
SystemState<2> state_of(const Mesh<2>& reference, const std::vector<Vec<2>>& x, const std::vector<Vec<2>>& v) {
  BodyState<2> body;
  body.name = "cell";
  body.reference = reference;
  body.x = x;
  body.v = v;
  body.mass.assign(x.size(), 1.0);
  body.fixed.assign(x.size(), 0);
  for (std::size_t n = 0; n < x.size(); ++n) {
    if (reference.nodes[n][0] == 0.0) body.fixed[n] = 0x1;
  }
  SystemState<2> state;
  state.bodies.push_back(body);
  return state;
}

std::vector<Vec<2>> forces_of(AxisymmetricCellFluidTerm& term, const SystemState<2>& state) {
  BodyForces<2> forces(1, std::vector<Vec<2>>(state.bodies[0].x.size(), Vec<2>::Zero()));
  term.add_forces(state, forces);
  return forces[0];
}

double largest_norm(const std::vector<Vec<2>>& values) {
  double largest = 0.0;
  for (const Vec<2>& value : values) largest = std::max(largest, value.norm());
  return largest;
}

double dot(const std::vector<Vec<2>>& a, const std::vector<Vec<2>>& b) {
  double sum = 0.0;
  for (std::size_t n = 0; n < a.size(); ++n) sum += a[n].dot(b[n]);
  return sum;
}

/// v_r = a r, v_z = b z + c r at positions x (rates in 1/s).
std::vector<Vec<2>> linear_field(const std::vector<Vec<2>>& x, double a, double b, double c) {
  std::vector<Vec<2>> v(x.size());
  for (std::size_t n = 0; n < x.size(); ++n) v[n] = Vec<2>(a * x[n][0], b * x[n][1] + c * x[n][0]);
  return v;
}

TEST(AxisymmetricFluid, ForcesAreMinusEnergyGradientVolumetric) {
  // Named for the verification filter *.ForcesAreMinusEnergyGradient*. At v = 0 the forces are
  // the volumetric part alone, -kappa ln(J_bar) b_a, which must be -dE/dx of E = sum V0 U(J_bar).
  const Mesh<2> reference = meridional_mesh(11);
  AxisymmetricCellFluidTerm term(0, reference, kFluid, kDensity);
  const std::vector<Vec<2>> x = jittered_positions(reference.nodes, 0.03 * kSpacing, 12);  // |J_bar - 1| ~ 1e-2
  SystemState<2> state = state_of(reference, x, std::vector<Vec<2>>(x.size(), Vec<2>::Zero()));
  const std::vector<Vec<2>> forces = forces_of(term, state);
  const double scale = largest_norm(forces);
  ASSERT_GT(scale, 0.0);
  // Central differences with a step of 1e-6 of the element size: truncation ~(1e-6)^2 = 1e-12
  // relative; round-off ~1e-16 E / step, E ~ kappa V t^2 against forces ~ kappa t V / h with
  // t ~ 1e-2 and 12 elements summed: ~1e-16 * 1e-2 * 12 * 1e6 ~ 1e-11 of the largest force. 1e-6
  // of the largest force bounds both with a wide margin. The axis nodes' r stays 0 (held).
  const double step = 1e-6 * kSpacing;
  double worst = 0.0;
  for (std::size_t n = 0; n < x.size(); ++n) {
    for (int d = 0; d < 2; ++d) {
      if (d == 0 && x[n][0] == 0.0) continue;
      SystemState<2> plus = state, minus = state;
      plus.bodies[0].x[n][d] += step;
      minus.bodies[0].x[n][d] -= step;
      const double derivative = (term.energy(plus).stored - term.energy(minus).stored) / (2.0 * step);
      worst = std::max(worst, std::fabs(forces[n][d] + derivative) / scale);
      EXPECT_NEAR(forces[n][d], -derivative, 1e-6 * scale) << "node " << n << ", component " << d;
    }
  }
  record_measurement("worst_relative_error", worst);
  EXPECT_FALSE(term.inverted_element(state).has_value());
}

TEST(AxisymmetricFluid, ViscosityIsLinearSymmetricDissipativeAndPassesThePatchTest) {
  const Mesh<2> reference = meridional_mesh(21);
  // kappa = 0: the forces are the viscous part alone, on a deformed state.
  AxisymmetricCellFluidTerm term(0, reference, CellFluid{0.0, kFluid.viscosity}, kDensity);
  const std::vector<Vec<2>> x = jittered_positions(reference.nodes, 0.05 * kSpacing, 22);
  const double speed = 1e-6;  // m/s
  const std::vector<Vec<2>> v1 = random_velocities(x, speed, 23), v2 = random_velocities(x, speed, 24);
  const double alpha = 0.7, beta = -1.9;
  std::vector<Vec<2>> combined(x.size());
  for (std::size_t n = 0; n < x.size(); ++n) combined[n] = alpha * v1[n] + beta * v2[n];
  const std::vector<Vec<2>> f1 = forces_of(term, state_of(reference, x, v1));
  const std::vector<Vec<2>> f2 = forces_of(term, state_of(reference, x, v2));
  const std::vector<Vec<2>> f12 = forces_of(term, state_of(reference, x, combined));
  // Linear in v: the same sums in another grouping, round-off (~1e-16 per term, a few dozen
  // terms per node) of the largest force: 1e-12.
  const double scale = std::max(largest_norm(f1), largest_norm(f2));
  double linearity = 0.0;
  for (std::size_t n = 0; n < x.size(); ++n) {
    linearity = std::max(linearity, (f12[n] - alpha * f1[n] - beta * f2[n]).norm() / scale);
  }
  record_measurement("linearity", linearity);
  EXPECT_LT(linearity, 1e-12);
  // Symmetric: w1 . C w2 = w2 . C w1, measured against sqrt((w1 C w1)(w2 C w2)) (Cauchy-Schwarz
  // bounds both sides by it): round-off of the element matrices' products, 1e-12.
  const double c12 = -dot(v1, f2), c21 = -dot(v2, f1), c11 = -dot(v1, f1), c22 = -dot(v2, f2);
  ASSERT_GT(c11, 0.0);
  ASSERT_GT(c22, 0.0);
  const double symmetry = std::fabs(c12 - c21) / std::sqrt(c11 * c22);
  record_measurement("symmetry", symmetry);
  EXPECT_LT(symmetry, 1e-12);
  // The dissipation rate int 2 mu d:d dV is -f . v: the same Gauss-point sums, 1e-12.
  const double dissipation = term.energy(state_of(reference, x, v1)).dissipation_rate;
  const double balance = std::fabs(dissipation - c11) / c11;
  record_measurement("dissipation_balance", balance);
  EXPECT_LT(balance, 1e-12);

  // Patch test: v_r = a r, v_z = b z is in equilibrium with the hoop term (s_rr = s_thth), so the
  // interior nodes' forces (the axis nodes' between the ends too: the axis has no area) vanish:
  // the 2 x 2 rule integrates (r dN_a/dr + N_a) det J exactly, round-off of the terms that
  // cancel, 1e-10 of the largest nodal force.
  const double a = 3.0, b = -1.2, c = 0.8;  // 1/s
  const std::vector<Vec<2>> patch = forces_of(term, state_of(reference, x, linear_field(x, a, b, 0.0)));
  const double patch_scale = largest_norm(patch);
  double patch_error = 0.0;
  for (std::size_t n = 0; n < x.size(); ++n) {
    if (kind_of(static_cast<int>(n)).interior) patch_error = std::max(patch_error, patch[n].norm() / patch_scale);
  }
  record_measurement("patch_linear_interior", patch_error);
  EXPECT_LT(patch_error, 1e-10);
  // v_z = c r is NOT in axisymmetric equilibrium: d(r s_rz)/dr / r = mu c / r. Integrated by
  // parts against N_a (the boundary term vanishes on the axis, r = 0, and off the node's
  // support), the interior node's force is the body force that would balance it,
  //   f_a,z = 2 pi mu c int N_a dA (plane area, current),  f_a,r = 0,
  // both integrands polynomials the rule integrates exactly: 1e-10 of the largest nodal force.
  const std::vector<Vec<2>> shear = forces_of(term, state_of(reference, x, linear_field(x, a, b, c)));
  std::vector<double> shape_integrals(x.size(), 0.0);
  for (const Mesh<2>::Element& element : reference.elements) {
    Q1<2>::NodalVectors corners;
    for (int k = 0; k < 4; ++k) corners.col(k) = x[element[k]];
    for (int q = 0; q < 4; ++q) {
      const Q1<2>::Point xi = Q1<2>::gauss_point(q);
      const double area = Q1<2>::jacobian(corners, Q1<2>::reference_gradients(xi)).determinant() * Q1<2>::gauss_weight;
      const Q1<2>::NodalValues shape = Q1<2>::shape_functions(xi);
      for (int k = 0; k < 4; ++k) shape_integrals[element[k]] += shape[k] * area;
    }
  }
  const double shear_scale = largest_norm(shear);
  double shear_error = 0.0;
  for (std::size_t n = 0; n < x.size(); ++n) {
    if (!kind_of(static_cast<int>(n)).interior) continue;
    const Vec<2> expected(0.0, 2.0 * std::numbers::pi * kFluid.viscosity * c * shape_integrals[n]);
    shear_error = std::max(shear_error, (shear[n] - expected).norm() / shear_scale);
  }
  record_measurement("patch_shear_body_force", shear_error);
  EXPECT_LT(shear_error, 1e-10);

  // The hoop part alone: v_r = a r, v_z = -2 a z is isochoric (d_rr = d_thth = a, d_zz = -2a)
  // and dissipates 2 mu (a^2 + a^2 + 4 a^2) V, V = pi a^2 b (the outer boundary is the
  // rectangle's); the rule integrates the constant density exactly: round-off, 1e-12.
  const std::vector<Vec<2>> isochoric_field = linear_field(reference.nodes, a, -2.0 * a, 0.0);
  const double isochoric = term.energy(state_of(reference, reference.nodes, isochoric_field)).dissipation_rate;
  const double volume = std::numbers::pi * kRadius * kRadius * kHeight;
  const double expected = 2.0 * kFluid.viscosity * 6.0 * a * a * volume;
  const double hoop_error = std::fabs(isochoric - expected) / expected;
  record_measurement("isochoric_dissipation", hoop_error);
  EXPECT_LT(hoop_error, 1e-12);
}

TEST(AxisymmetricFluid, HomogeneousStretchGivesUniformJBarAndInteriorEquilibrium) {
  // r = lambda R, z = nu Z on a distorted mesh: every revolved volume scales by lambda^2 nu, and
  // the interior nodes' volumetric forces cancel (sum_e b_a^e = dV_total/dx_a = 0 for a node
  // inside, and on the axis between the ends); with the homogeneous rate v_r = (dlambda/dt / lambda) r,
  // v_z = (dnu/dt / nu) z the viscous ones too (the patch test). J_bar: round-off of the Pappus
  // sums, 1e-13; forces: round-off of the cancelling terms, 1e-10 of the largest nodal force.
  const Mesh<2> reference = meridional_mesh(31);
  AxisymmetricCellFluidTerm term(0, reference, kFluid, kDensity);
  const double lambda = 1.003, nu = 0.996;  // J_bar - 1 ~ 2e-3: ln J_bar kappa ~ 4e5 Pa
  std::vector<Vec<2>> x = reference.nodes;
  for (Vec<2>& p : x) p = Vec<2>(lambda * p[0], nu * p[1]);
  const SystemState<2> state = state_of(reference, x, linear_field(x, 5.0, -4.0, 0.0));
  double worst_jacobian = 0.0;
  for (int e = 0; e < term.element_count(); ++e) {
    worst_jacobian = std::max(worst_jacobian, std::fabs(term.mean_jacobian(x, e) / (lambda * lambda * nu) - 1.0));
  }
  record_measurement("mean_jacobian", worst_jacobian);
  EXPECT_LT(worst_jacobian, 1e-13);
  const std::vector<Vec<2>> forces = forces_of(term, state);
  const double scale = largest_norm(forces);
  double worst = 0.0;
  for (std::size_t n = 0; n < x.size(); ++n) {
    if (kind_of(static_cast<int>(n)).interior) worst = std::max(worst, forces[n].norm() / scale);
  }
  record_measurement("interior_force", worst);
  EXPECT_LT(worst, 1e-10);
}

TEST(AxisymmetricFluid, LumpedMassesAreTheRevolvedBody) {
  // rho pi a^2 b: the 2 x 2 rule integrates N_a R det J0 exactly on any quad (degree 2 per
  // variable), so the sum is Pappus's volume to round-off, 1e-12.
  const Mesh<2> reference = meridional_mesh(41);
  const AxisymmetricCellFluidTerm term(0, reference, kFluid, kDensity);
  double total = 0.0;
  for (const double m : term.lumped_masses()) {
    EXPECT_GT(m, 0.0);  // the axis nodes' rings too: their N_a reaches R > 0
    total += m;
  }
  const double expected = kDensity * std::numbers::pi * kRadius * kRadius * kHeight;
  record_measurement("mass_error", std::fabs(total - expected) / expected);
  EXPECT_NEAR(total, expected, 1e-12 * expected);
}

TEST(AxisymmetricFluid, PreparedOperatorDiagonalAndBulkTangent) {
  const Mesh<2> reference = meridional_mesh(51);
  AxisymmetricCellFluidTerm term(0, reference, kFluid, kDensity);
  ASSERT_TRUE(term.take_stiffness_implicitly());
  const std::vector<Vec<2>> x = jittered_positions(reference.nodes, 0.03 * kSpacing, 52);
  const SystemState<2> state = state_of(reference, x, std::vector<Vec<2>>(x.size(), Vec<2>::Zero()));
  const std::size_t nodes = x.size();
  const double weight = 2e-10;  // s: theta dt at a step near the paper's
  std::vector<Vec<2>> diagonal(nodes), off_diagonal(nodes), unit(nodes, Vec<2>::Zero()), f(nodes);
  term.prepare_viscous_operator(state, weight, diagonal, off_diagonal);
  // The diagonal and the r-z entries of C + w_K K against the operator applied to unit vectors:
  // the same element sums in another order, round-off, 1e-12 of the largest diagonal entry.
  double largest = 0.0;
  for (const Vec<2>& entry : diagonal) largest = std::max(largest, entry.maxCoeff());
  double worst = 0.0;
  for (std::size_t n = 0; n < nodes; ++n) {
    for (int d = 0; d < 2; ++d) {
      unit[n][d] = 1.0;
      term.viscous_forces(unit, f);
      unit[n][d] = 0.0;
      worst = std::max(worst, std::fabs(diagonal[n][d] + f[n][d]) / largest);
      if (d == 1) worst = std::max(worst, std::fabs(off_diagonal[n][0] + f[n][0]) / largest);
    }
    EXPECT_EQ(off_diagonal[n][1], 0.0);
  }
  record_measurement("diagonal_error", worst);
  EXPECT_LT(worst, 1e-12);
  // The bulk's share: viscous_forces - stiffness_forces is the operator without it (a prepare at
  // weight 0), to round-off of the sums, 1e-12 of the largest force.
  const double speed = 1e-6;  // m/s
  const std::vector<Vec<2>> w = random_velocities(x, speed, 53);
  std::vector<Vec<2>> with_bulk(nodes), stiffness(nodes), without_bulk(nodes);
  term.viscous_forces(w, with_bulk);
  term.stiffness_forces(w, stiffness);
  ASSERT_GT(largest_norm(stiffness), 0.0);
  term.prepare_viscous_operator(state, 0.0, diagonal, {});
  term.viscous_forces(w, without_bulk);
  double split = 0.0;
  for (std::size_t n = 0; n < nodes; ++n) {
    split = std::max(split, (with_bulk[n] - stiffness[n] - without_bulk[n]).norm());
  }
  record_measurement("bulk_split", split / largest_norm(with_bulk));
  EXPECT_LT(split, 1e-12 * largest_norm(with_bulk));
  // At the reference state (J_bar = 1, so 1 + ln J_bar = 1 and the pressure is 0) K is exactly
  // -d f_vol / dx: the volumetric forces' central difference along w, step 1e-6 of the elements
  // (truncation ~1e-12, round-off ~1e-16 / 1e-6 of the forces' size), to 1e-7 of K w.
  const SystemState<2> at_rest = state_of(reference, reference.nodes, std::vector<Vec<2>>(nodes, Vec<2>::Zero()));
  term.prepare_viscous_operator(at_rest, weight, diagonal, {});
  term.stiffness_forces(w, stiffness);  // -w_K K w
  const double step = 1e-6 * kSpacing / speed;  // s: the positions move by w step, 1e-6 of an element
  SystemState<2> plus = at_rest, minus = at_rest;
  for (std::size_t n = 0; n < nodes; ++n) {
    plus.bodies[0].x[n] += step * w[n];
    minus.bodies[0].x[n] -= step * w[n];
  }
  const std::vector<Vec<2>> f_plus = forces_of(term, plus), f_minus = forces_of(term, minus);
  const double tangent_scale = largest_norm(stiffness);
  double tangent = 0.0;
  for (std::size_t n = 0; n < nodes; ++n) {
    const Vec<2> derivative = (f_plus[n] - f_minus[n]) / (2.0 * step);  // = -K w
    tangent = std::max(tangent, (weight * derivative - stiffness[n]).norm() / tangent_scale);
  }
  record_measurement("tangent_error", tangent);
  EXPECT_LT(tangent, 1e-7);
}

TEST(AxisymmetricFluid, ImplicitViscosityLeavesTheVolumetricPartAndDropsItsLimit) {
  const Mesh<2> reference = meridional_mesh(61);
  const std::vector<Vec<2>> x = jittered_positions(reference.nodes, 0.03 * kSpacing, 62);
  const std::vector<Vec<2>> v = random_velocities(x, 1e-6, 63);
  const SystemState<2> state = state_of(reference, x, v);
  const SystemState<2> at_rest = state_of(reference, x, std::vector<Vec<2>>(x.size(), Vec<2>::Zero()));
  AxisymmetricCellFluidTerm explicit_term(0, reference, kFluid, kDensity);
  AxisymmetricCellFluidTerm implicit_term(0, reference, kFluid, kDensity);
  implicit_term.take_viscosity_implicitly();
  EXPECT_TRUE(implicit_term.viscosity_is_implicit());
  const std::vector<Vec<2>> full = forces_of(explicit_term, state);
  const std::vector<Vec<2>> volumetric = forces_of(explicit_term, at_rest);  // v = 0: kappa ln J_bar alone
  const std::vector<Vec<2>> split = forces_of(implicit_term, state);
  // The same element sums with the viscous terms left out instead of zero: bit for bit.
  for (std::size_t n = 0; n < x.size(); ++n) EXPECT_EQ(split[n], volumetric[n]) << "node " << n;
  EXPECT_EQ(implicit_term.energy(state).dissipation_rate, 0.0);
  EXPECT_EQ(implicit_term.energy(state).stored, explicit_term.energy(state).stored);
  const std::vector<StepLimit> limits = implicit_term.step_limits(state);
  ASSERT_EQ(limits.size(), 1u);
  EXPECT_EQ(limits[0].mechanism, "cell_acoustic");
  // The implicit path's C (prepared, cached) against the explicit forces' viscous part: the
  // same quadrature in another grouping, round-off, 1e-12 of the largest viscous force.
  std::vector<Vec<2>> diagonal(x.size()), viscous(x.size());
  implicit_term.prepare_viscous_operator(state, 1e-10, diagonal, {});  // no bulk: not taken
  implicit_term.viscous_forces(v, viscous);
  std::vector<Vec<2>> explicit_viscous(x.size());
  for (std::size_t n = 0; n < x.size(); ++n) explicit_viscous[n] = full[n] - volumetric[n];
  // The subtraction full - volumetric loses the digits of the volumetric forces (kappa ln J_bar
  // ~ 1e6 Pa against 2 mu d ~ 1e-2 Pa): compare against their size instead.
  const double volumetric_scale = largest_norm(volumetric);
  double worst = 0.0;
  for (std::size_t n = 0; n < x.size(); ++n) worst = std::max(worst, (viscous[n] - explicit_viscous[n]).norm());
  record_measurement("implicit_vs_explicit_viscous", worst / volumetric_scale);
  EXPECT_LT(worst, 1e-14 * volumetric_scale);
  std::vector<Vec<2>> stiffness(x.size());
  implicit_term.stiffness_forces(v, stiffness);
  EXPECT_EQ(largest_norm(stiffness), 0.0);
}

TEST(AxisymmetricFluid, ViscousForcesMatchExplicitPathWithoutBulk) {
  // kappa = 0 isolates the viscosity: the cached C applied to v equals add_forces, the same
  // Gauss-point products grouped as B^T W B instead of B^T (W B v): round-off, 1e-12.
  const Mesh<2> reference = meridional_mesh(71);
  AxisymmetricCellFluidTerm term(0, reference, CellFluid{0.0, kFluid.viscosity}, kDensity);
  const std::vector<Vec<2>> x = jittered_positions(reference.nodes, 0.05 * kSpacing, 72);
  const std::vector<Vec<2>> v = random_velocities(x, 1e-6, 73);
  const SystemState<2> state = state_of(reference, x, v);
  const std::vector<Vec<2>> explicit_forces = forces_of(term, state);
  std::vector<Vec<2>> diagonal(x.size()), implicit_forces(x.size());
  term.prepare_viscous_operator(state, 0.0, diagonal, {});
  term.viscous_forces(v, implicit_forces);
  const double scale = largest_norm(explicit_forces);
  double worst = 0.0;
  for (std::size_t n = 0; n < x.size(); ++n) {
    worst = std::max(worst, (implicit_forces[n] - explicit_forces[n]).norm() / scale);
  }
  record_measurement("explicit_vs_prepared", worst);
  EXPECT_LT(worst, 1e-12);
}

TEST(AxisymmetricFluid, StepLimitsBoundTheAssembledOperator) {
  // On the undistorted grid (squares of 0.75 x 0.667 um) the acoustic limit is l / c with
  // l = A / longest edge (round-off, 1e-12). The viscous limit 2 / lambda_e must not exceed
  // 2 / lambda_max(M^-1 C) of the assembled operator on the free components (the axis nodes'
  // radial ones held), lambda from the generalized symmetric eigenproblem C u = lambda M u.
  for (const bool distorted : {false, true}) {
    const Mesh<2> reference =
        distorted ? meridional_mesh(81) : make_box<2>(Vec<2>(0.0, 0.0), Vec<2>(kRadius, kHeight), {kCellsR, kCellsZ});
    AxisymmetricCellFluidTerm term(0, reference, kFluid, kDensity);
    const std::vector<Vec<2>> at_rest(reference.nodes.size(), Vec<2>::Zero());
    const SystemState<2> state = state_of(reference, reference.nodes, at_rest);
    const std::vector<StepLimit> limits = term.step_limits(state);
    ASSERT_EQ(limits.size(), 2u);
    EXPECT_EQ(limits[0].mechanism, "cell_acoustic");
    EXPECT_EQ(limits[1].mechanism, "cell_viscous");
    if (!distorted) {
      const double h_r = kRadius / kCellsR, h_z = kHeight / kCellsZ;
      const double length = h_r * h_z / std::max(h_r, h_z);
      EXPECT_NEAR(limits[0].dt, length / cell_fluid_sound_speed(kFluid, kDensity), 1e-12 * limits[0].dt);
    }
    // The assembled C (from the prepared operator on unit vectors) and M on the free components.
    const std::size_t nodes = reference.nodes.size();
    std::vector<int> free;
    for (std::size_t n = 0; n < nodes; ++n) {
      for (int d = 0; d < 2; ++d) {
        if (!(state.bodies[0].fixed[n] & (1u << d))) free.push_back(static_cast<int>(2 * n) + d);
      }
    }
    std::vector<Vec<2>> diagonal(nodes), unit(nodes, Vec<2>::Zero()), f(nodes);
    term.prepare_viscous_operator(state, 0.0, diagonal, {});
    const int size = static_cast<int>(free.size());
    Eigen::MatrixXd viscosity(size, size), mass = Eigen::MatrixXd::Zero(size, size);
    const std::vector<double> masses = term.lumped_masses();
    for (int j = 0; j < size; ++j) {
      unit[free[j] / 2][free[j] % 2] = 1.0;
      term.viscous_forces(unit, f);
      unit[free[j] / 2][free[j] % 2] = 0.0;
      for (int i = 0; i < size; ++i) viscosity(i, j) = -f[free[i] / 2][free[i] % 2];
      mass(j, j) = masses[free[j] / 2];
    }
    // The prepared C is symmetric to round-off of its element products (1e-12 of its largest entry).
    const double asymmetry = (viscosity - viscosity.transpose()).cwiseAbs().maxCoeff() / viscosity.cwiseAbs().maxCoeff();
    record_measurement("prepared_asymmetry_" + std::string(distorted ? "distorted" : "grid"), asymmetry);
    EXPECT_LT(asymmetry, 1e-12);
    const Eigen::MatrixXd symmetric = 0.5 * (viscosity + viscosity.transpose());
    const Eigen::GeneralizedSelfAdjointEigenSolver<Eigen::MatrixXd> solver(symmetric, mass);
    const double exact = 2.0 / solver.eigenvalues().maxCoeff();  // s: forward Euler's limit
    const std::string tag = distorted ? "distorted" : "grid";
    record_measurement("viscous_bound_over_exact_" + tag, limits[1].dt / exact);
    record_measurement("viscous_limit_s_" + tag, limits[1].dt);
    EXPECT_LE(limits[1].dt, exact);
    // The plane kernel's estimate l^2 / (2 d mu / rho) on the same elements, for comparison.
    const double h = std::min(kRadius / kCellsR, kHeight / kCellsZ);
    record_measurement("plane_estimate_over_bound_" + tag, h * h * kDensity / (4.0 * kFluid.viscosity) / limits[1].dt);
    // With the axis nodes' radial components counted (fixed left empty) the bound only tightens.
    SystemState<2> unheld = state;
    unheld.bodies[0].fixed.clear();
    const double unheld_dt = term.step_limits(unheld)[1].dt;
    record_measurement("viscous_limit_unheld_over_held_" + tag, unheld_dt / limits[1].dt);
    EXPECT_LE(unheld_dt, limits[1].dt);
  }
}

TEST(AxisymmetricFluid, FoldedElementIsReported) {
  // Pushing an interior node across its element's opposite corner folds the elements around it:
  // a Gauss-point Jacobian turns negative before J_bar does.
  const Mesh<2> reference = make_box<2>(Vec<2>(0.0, 0.0), Vec<2>(kRadius, kHeight), {kCellsR, kCellsZ});
  const AxisymmetricCellFluidTerm term(0, reference, kFluid, kDensity);
  std::vector<Vec<2>> x = reference.nodes;
  const SystemState<2> intact = state_of(reference, x, std::vector<Vec<2>>(x.size(), Vec<2>::Zero()));
  EXPECT_FALSE(term.inverted_element(intact).has_value());
  const int node = 1 + (kCellsR + 1) * 1;  // (i, j) = (1, 1)
  x[node] += Vec<2>(1.2 * kRadius / kCellsR, 1.2 * kHeight / kCellsZ);
  const SystemState<2> folded = state_of(reference, x, std::vector<Vec<2>>(x.size(), Vec<2>::Zero()));
  const std::optional<ElementFailure> failure = term.inverted_element(folded);
  ASSERT_TRUE(failure.has_value());
  EXPECT_LE(failure->jacobian, 0.0);
  EXPECT_EQ(failure->body, 0);
}

TEST(AxisymmetricFluid, RefusesClockwiseAndOffAxisMeshes) {
  Mesh<2> mesh = make_box<2>(Vec<2>(0.0, 0.0), Vec<2>(kRadius, kHeight), {2, 2});
  Mesh<2> clockwise = mesh;
  for (Mesh<2>::Element& element : clockwise.elements) std::swap(element[1], element[3]);
  EXPECT_THROW(AxisymmetricCellFluidTerm(0, clockwise, kFluid, kDensity), std::invalid_argument);
  Mesh<2> negative = mesh;
  negative.nodes[0][0] = -1e-9;
  EXPECT_THROW(AxisymmetricCellFluidTerm(0, negative, kFluid, kDensity), std::invalid_argument);
  EXPECT_THROW(AxisymmetricCellFluidTerm(0, mesh, kFluid, 0.0), std::invalid_argument);
  EXPECT_EQ(AxisymmetricCellFluidTerm(0, mesh, kFluid, kDensity).name(), "cell_fluid_axisymmetric");
}

}  // namespace
}  // namespace cellspread
