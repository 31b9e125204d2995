// The axisymmetric Q1 element (fem/axisymmetric.hpp) with the substrate's laws: forces are minus
// the derivative of the revolved energy, a uniform radial-axial stretch is reproduced with zero
// interior forces (the patch test with the hoop terms), and a rigid axial shift stores nothing.

#include "fem/axisymmetric.hpp"
#include "fem/nodal_block.hpp"
#include "helpers/operator_products.hpp"
#include "interfaces/axisymmetric_surface.hpp"
#include "mesh/box.hpp"
#include "substrate/axisymmetric_elastic_term.hpp"
#include "substrate/neo_hookean_law.hpp"
#include "substrate/substrate_laws.hpp"
#include "substrate/svk_law.hpp"

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <random>
#include <vector>

namespace {

using namespace cellspread;

template <class Law>
using LawStress = AxisymmetricLawStress<Law>;

const SvkMaterial kMaterial = svk_from_young_poisson(2.2e5, 0.45);  // Pa: the paper's substrate, a less stiff nu

/// A distorted quad off the axis (m): corners in VTK order.
Q1<2>::NodalVectors distorted_quad() {
  Q1<2>::NodalVectors x;
  x << 1.0e-6, 2.1e-6, 2.3e-6, 0.8e-6,
       0.0, 0.2e-6, 1.1e-6, 0.9e-6;
  return x;
}

template <class Law>
void expect_forces_are_minus_energy_gradient() {
  const LawStress<Law> law{kMaterial};
  const Q1<2>::NodalVectors reference = distorted_quad();
  std::mt19937 random(7);
  std::uniform_real_distribution<double> displacement(-0.15e-6, 0.15e-6);
  Q1<2>::NodalVectors current = reference;
  for (int a = 0; a < 4; ++a) {
    for (int d = 0; d < 2; ++d) current(d, a) += displacement(random);
  }
  Q1<2>::NodalVectors forces, unused;
  axisymmetric_element_forces(law, reference, current, forces);
  // Central differences with step 1e-6 of the element size: truncation ~1e-12 relative, round-off
  // ~1e-16 / 1e-6 = 1e-10 relative of the energy's scale; 1e-6 of the largest force bounds both.
  const double step = 1e-12;  // m
  const double scale = forces.cwiseAbs().maxCoeff();
  for (int a = 0; a < 4; ++a) {
    for (int d = 0; d < 2; ++d) {
      Q1<2>::NodalVectors plus = current, minus = current;
      plus(d, a) += step;
      minus(d, a) -= step;
      const double derivative =
          (axisymmetric_element_forces(law, reference, plus, unused) - axisymmetric_element_forces(law, reference, minus, unused)) /
          (2.0 * step);
      EXPECT_NEAR(forces(d, a), -derivative, 1e-6 * scale) << "corner " << a << ", component " << d;
    }
  }
}

TEST(Axisymmetric, ForcesAreMinusEnergyGradientSvk) { expect_forces_are_minus_energy_gradient<StVenantKirchhoff>(); }
TEST(Axisymmetric, ForcesAreMinusEnergyGradientNeoHookean) { expect_forces_are_minus_energy_gradient<NeoHookean>(); }

/// A 3 x 3 patch of distorted quads on [R0, R0 + L] x [0, L]: the 16 nodes, row by row.
std::vector<Eigen::Vector2d> patch_nodes(double r0, double length) {
  std::vector<Eigen::Vector2d> nodes;
  for (int j = 0; j <= 3; ++j) {
    for (int i = 0; i <= 3; ++i) {
      Eigen::Vector2d p(r0 + length * i / 3.0, length * j / 3.0);
      const bool interior = i > 0 && i < 3 && j > 0 && j < 3;
      if (interior) p += length * Eigen::Vector2d(0.07 * (i == 1 ? 1 : -1), 0.05 * (j == 1 ? -1 : 1));
      nodes.push_back(p);
    }
  }
  return nodes;
}

std::array<int, 4> patch_element(int i, int j) {
  const int base = 4 * j + i;
  return {base, base + 1, base + 5, base + 4};
}

template <class Law>
std::vector<Eigen::Vector2d> patch_forces(const std::vector<Eigen::Vector2d>& reference,
                                          const std::vector<Eigen::Vector2d>& current) {
  const LawStress<Law> law{kMaterial};
  std::vector<Eigen::Vector2d> forces(reference.size(), Eigen::Vector2d::Zero());
  for (int j = 0; j < 3; ++j) {
    for (int i = 0; i < 3; ++i) {
      const std::array<int, 4> element = patch_element(i, j);
      Q1<2>::NodalVectors x0, x, f;
      for (int a = 0; a < 4; ++a) {
        x0.col(a) = reference[element[a]];
        x.col(a) = current[element[a]];
      }
      axisymmetric_element_forces(law, x0, x, f);
      for (int a = 0; a < 4; ++a) forces[element[a]] += f.col(a);
    }
  }
  return forces;
}

TEST(Axisymmetric, UniformRadialAndAxialStretchLeavesInteriorNodesInEquilibrium) {
  // r = alpha R, z = beta Z + c: F = diag(alpha, beta, alpha) everywhere, sigma_rr = sigma_thth,
  // so div sigma = d sigma_rr / dr + (sigma_rr - sigma_thth) / r = 0. The 2 x 2 rule integrates
  // (R dN_a/dR + N_a) det J0 exactly on any quad (degree 2 per variable), so the interior nodes'
  // forces vanish to round-off: 1e-10 of the boundary nodes' (terms of their size cancel).
  const std::vector<Eigen::Vector2d> reference = patch_nodes(2e-6, 3e-6);
  std::vector<Eigen::Vector2d> current = reference;
  for (Eigen::Vector2d& p : current) p = Eigen::Vector2d(1.04 * p[0], 0.97 * p[1] + 0.3e-6);
  for (const auto& forces : {patch_forces<StVenantKirchhoff>(reference, current), patch_forces<NeoHookean>(reference, current)}) {
    double boundary = 0.0;
    for (const Eigen::Vector2d& f : forces) boundary = std::max(boundary, f.norm());
    ASSERT_GT(boundary, 0.0);
    for (const int interior : {5, 6, 9, 10}) EXPECT_LT(forces[interior].norm(), 1e-10 * boundary) << "node " << interior;
  }
}

TEST(Axisymmetric, RigidAxialShiftStoresNothing) {
  // A rigid motion along the axis (the only one an axisymmetric body has): F = I, W = 0, f = 0,
  // up to the round-off of F (a strain of ~1e-16 from the shifted coordinates): against the
  // element's force per unit strain E V / h, 1e-14; the energy, quadratic in it, to 1e-28 of E V.
  const LawStress<StVenantKirchhoff> law{kMaterial};
  const Q1<2>::NodalVectors reference = distorted_quad();
  Q1<2>::NodalVectors current = reference;
  current.row(1).array() += 0.4e-6;
  Q1<2>::NodalVectors forces;
  double volume = 0.0;
  for (int q = 0; q < 4; ++q) volume += axisymmetric_gauss_point(reference, q).weighted_volume;
  const double youngs = 2.2e5, size = 1e-6;  // Pa, m (the quad's edges)
  EXPECT_LT(std::fabs(axisymmetric_element_forces(law, reference, current, forces)), 1e-28 * youngs * volume);
  EXPECT_LT(forces.cwiseAbs().maxCoeff(), 1e-14 * youngs * volume / size);
}

TEST(Axisymmetric, RevolvedVolumeIsPappus) {
  // Pappus: the volume of a revolved quad is 2 pi times its area times its centroid's radius;
  // the 2 x 2 rule integrates R det J0 exactly (degree 2 per variable): 1e-14 relative.
  const Q1<2>::NodalVectors x = distorted_quad();
  double volume = 0.0;
  for (int q = 0; q < 4; ++q) volume += axisymmetric_gauss_point(x, q).weighted_volume;
  // The quad's area and centroid radius by the shoelace formula.
  double area = 0.0, moment = 0.0;
  for (int a = 0; a < 4; ++a) {
    const int b = (a + 1) % 4;
    const double cross = x(0, a) * x(1, b) - x(0, b) * x(1, a);
    area += 0.5 * cross;
    moment += cross * (x(0, a) + x(0, b)) / 6.0;
  }
  EXPECT_NEAR(volume, 2.0 * std::numbers::pi * moment, 1e-14 * volume);
  EXPECT_GT(area, 0.0);
}

TEST(AxisymmetricSubstrate, MassesAreTheRevolvedBodysAndTheLimitIsTheElementsOwn) {
  // A disc of radius 3 um and thickness 1 um, 6 x 2 square quads of 0.5 um, from the axis: the
  // lumped masses add to rho pi R^2 H (Pappus, integrated exactly: 1e-14), and the acoustic limit
  // is h / c_p on squares (characteristic length h: round-off).
  const Mesh<2> mesh = make_box<2>(Vec<2>(0.0, -1e-6), Vec<2>(3e-6, 0.0), {6, 2});
  const double density = 1000.0;
  const AxisymmetricSubstrateTerm term(0, mesh, kMaterial, density);
  double total = 0.0;
  for (const double m : term.lumped_masses()) total += m;
  const double expected = density * std::numbers::pi * 9e-12 * 1e-6;
  EXPECT_NEAR(total, expected, 1e-14 * expected);
  SystemState<2> state;
  BodyState<2> body;
  body.x = mesh.nodes;
  body.v.assign(mesh.nodes.size(), Vec<2>::Zero());
  body.fixed.assign(mesh.nodes.size(), 0);
  body.mass = term.lumped_masses();
  body.reference = mesh;
  state.bodies.push_back(body);
  const std::vector<StepLimit> limits = term.step_limits(state);
  ASSERT_EQ(limits.size(), 1u);
  EXPECT_NEAR(limits[0].dt, 0.5e-6 / svk_wave_speed(kMaterial, density), 1e-12 * limits[0].dt);
  // At rest: no force, no energy (below); compressed axially by 1e-3: a positive energy, and the forces
  // sum to zero along z (no external load; the net radial force of rings need not vanish).
  BodyForces<2> forces(1, std::vector<Vec<2>>(mesh.nodes.size(), Vec<2>::Zero()));
  SystemState<2> compressed = state;
  for (Vec<2>& x : compressed.bodies[0].x) x[1] *= 1.0 - 1e-3;
  AxisymmetricSubstrateTerm mutable_term(0, mesh, kMaterial, density);
  mutable_term.add_forces(state, forces);
  double largest = 0.0;
  for (const Vec<2>& f : forces[0]) largest = std::max(largest, f.norm());
  // At rest F = I up to the round-off of x grad N (~1e-16): forces below 1e-14 of E V / h, the
  // energy (quadratic in it) below 1e-28 of E V, V the whole disc.
  const double volume = std::numbers::pi * 9e-12 * 1e-6, youngs = 2.2e5, size = 0.5e-6;
  EXPECT_LT(largest, 1e-14 * youngs * volume / size);
  EXPECT_LT(std::fabs(term.energy(state).stored), 1e-28 * youngs * volume);
  mutable_term.add_forces(compressed, forces);
  double axial = 0.0, scale = 0.0;
  for (const Vec<2>& f : forces[0]) {
    axial += f[1];
    scale = std::max(scale, std::fabs(f[1]));
  }
  EXPECT_GT(term.energy(compressed).stored, 0.0);
  EXPECT_LT(std::fabs(axial), 1e-12 * scale);
  EXPECT_FALSE(term.inverted_element(compressed).has_value());
}

TEST(AxisymmetricSurface, FrustumAreaGradientIsItsDerivative) {
  // Central differences with a step of 1e-7 of the segment: truncation ~1e-14, round-off
  // ~1e-16 / 1e-7 of the area's scale: 1e-8 of the gradient.
  const Vec<2> a(1.3e-6, 0.2e-6), b(2.1e-6, 1.7e-6);
  const RevolvedSegmentGradient g = revolved_segment_area_gradient(a, b);
  const double step = 1e-13;
  for (int d = 0; d < 2; ++d) {
    Vec<2> e = Vec<2>::Zero();
    e[d] = step;
    EXPECT_NEAR(g.at_a[d], (revolved_segment_area(a + e, b) - revolved_segment_area(a - e, b)) / (2 * step), 1e-8 * g.at_a.norm());
    EXPECT_NEAR(g.at_b[d], (revolved_segment_area(a, b + e) - revolved_segment_area(a, b - e)) / (2 * step), 1e-8 * g.at_b.norm());
  }
  // A segment parallel to the axis at radius c sweeps a cylinder 2 pi c l exactly (round-off).
  EXPECT_NEAR(revolved_segment_area(Vec<2>(2e-6, 0.0), Vec<2>(2e-6, 3e-6)), 2 * std::numbers::pi * 2e-6 * 3e-6, 1e-26);
}

TEST(AxisymmetricSurface, SphereMeridianGivesAreaVolumeAndLaplaceToSecondOrder) {
  // The meridian of a sphere of radius R, N chords from pole to pole (nodes on the circle),
  // closed along the axis: the frusta's area and the revolved polygon's volume approach 4 pi R^2
  // and 4/3 pi R^3, and the pressure that balances the tension on it under a uniform scaling,
  // gamma dA/dV = gamma 2 A / (3 V), approaches Laplace's 2 gamma / R, each to second order in
  // the chord (observed between N = 32 and 64: 2 +- 0.05, the asymptotic range by then).
  const double radius = 5e-6;
  const auto measure = [&](int chords) {
    std::vector<Vec<2>> nodes;
    for (int i = 0; i <= chords; ++i) {
      const double angle = -0.5 * std::numbers::pi + std::numbers::pi * i / chords;
      nodes.push_back(radius * Vec<2>(std::cos(angle), std::sin(angle)));
    }
    nodes.front()[0] = nodes.back()[0] = 0.0;  // the poles on the axis exactly
    double area = 0.0, volume = 0.0;
    for (int i = 0; i < chords; ++i) {
      area += revolved_segment_area(nodes[i], nodes[i + 1]);
      volume += revolved_edge_volume(nodes[i], nodes[i + 1]);
    }
    volume += revolved_edge_volume(nodes.back(), nodes.front());  // the axis: no volume of its own
    return std::array<double, 3>{area, volume, 2.0 * area / (3.0 * volume)};
  };
  const std::array<double, 3> exact{4 * std::numbers::pi * radius * radius, 4.0 / 3.0 * std::numbers::pi * std::pow(radius, 3),
                                    2.0 / radius};
  const auto coarse = measure(32), fine = measure(64);
  for (int k = 0; k < 3; ++k) {
    const double coarse_error = std::fabs(coarse[k] / exact[k] - 1.0), fine_error = std::fabs(fine[k] / exact[k] - 1.0);
    EXPECT_LT(fine_error, 1e-3) << k;  // (pi / 64)^2 / 6 ~ 4e-4 for the chords' sagitta
    EXPECT_NEAR(std::log2(coarse_error / fine_error), 2.0, 0.05) << k;
  }
}

}  // namespace

namespace {

/// A disc from the axis, 6 x 3 quads of 0.5 um with the interior nodes moved by up to 0.1 of
/// that (the axis column stays at r = 0), as one body's state at its reference positions.
SystemState<2> distorted_disc_state(const Mesh<2>& mesh) {
  SystemState<2> state;
  BodyState<2> body;
  body.reference = mesh;
  body.x = mesh.nodes;
  body.v.assign(mesh.nodes.size(), Vec<2>::Zero());
  body.fixed.assign(mesh.nodes.size(), 0);
  state.bodies.push_back(body);
  return state;
}

Mesh<2> distorted_disc() {
  Mesh<2> mesh = make_box<2>(Vec<2>(0.0, -1.5e-6), Vec<2>(3e-6, 0.0), {6, 3});
  std::mt19937 random(11);
  std::uniform_real_distribution<double> shift(-0.05e-6, 0.05e-6);
  for (Vec<2>& node : mesh.nodes) {
    const bool on_boundary = node[0] < 1e-12 || node[0] > 3e-6 - 1e-12 || node[1] < -1.5e-6 + 1e-12 || node[1] > -1e-12;
    if (!on_boundary) node += Vec<2>(shift(random), shift(random));
  }
  return mesh;
}

/// The largest |(w_K K_lambda w) / w_K - d f_lambda / d eps (x + eps w)| over the largest
/// derivative, f_lambda = f(lambda, mu) - f(0, mu), at positions x (central differences).
double volumetric_tangent_error(const Mesh<2>& mesh, const std::vector<Vec<2>>& x, const std::vector<Vec<2>>& w,
                                const SvkMaterial& material = kMaterial) {
  SvkMaterial shear_material = material;
  shear_material.lambda = 0.0;
  AxisymmetricSubstrateTerm term(0, mesh, material, 1000.0), shear_only(0, mesh, shear_material, 1000.0);
  SystemState<2> state = distorted_disc_state(mesh);
  state.bodies[0].x = x;
  EXPECT_TRUE(term.take_stiffness_implicitly());
  const std::size_t n = x.size();
  const double weight = 1e-8;  // s: theta dt of a twin step
  std::vector<Vec<2>> diagonal(n), k_w(n);
  term.prepare_viscous_operator(state, weight, diagonal, {});
  term.viscous_forces(w, k_w);
  const double epsilon = 1e-4 * 0.5e-6;
  std::vector<Vec<2>> derivative(n, Vec<2>::Zero());
  for (const double sign : {1.0, -1.0}) {
    SystemState<2> shifted = state;
    for (std::size_t i = 0; i < n; ++i) shifted.bodies[0].x[i] = x[i] + sign * epsilon * w[i];
    BodyForces<2> all(1, std::vector<Vec<2>>(n, Vec<2>::Zero())), shear(1, std::vector<Vec<2>>(n, Vec<2>::Zero()));
    term.add_forces(shifted, all);
    shear_only.add_forces(shifted, shear);
    for (std::size_t i = 0; i < n; ++i) derivative[i] += sign * (all[0][i] - shear[0][i]) / (2.0 * epsilon);
  }
  double scale = 0.0, error = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    scale = std::max(scale, derivative[i].cwiseAbs().maxCoeff());
    error = std::max(error, (k_w[i] / weight - derivative[i]).cwiseAbs().maxCoeff());
  }
  return error / scale;
}

std::vector<Vec<2>> random_velocities(std::size_t n, unsigned seed) {
  std::mt19937 random(seed);
  std::uniform_real_distribution<double> value(-1.0, 1.0);
  std::vector<Vec<2>> w(n);
  for (Vec<2>& v : w) v = Vec<2>(value(random), value(random));
  return w;
}

}  // namespace

TEST(AxisymmetricSubstrate, ImplicitVolumetricOperatorIsTheLambdaForcesDerivative) {
  // The implicit lambda part (time.scheme with the substrate's bulk): -w_K K_lambda w is w_K times
  // the derivative along w of the lambda tr(E) forces, without their geometric term lambda tr(E)
  // grad_X N . grad_X N. On a distorted disc through the axis (the hoop term N_a / R largest
  // beside it), shifted axially (E = 0, so the left-out term is exactly 0) the operator is the
  // whole derivative: central differences with step 1e-4 of h err by ~1e-8 relative (the forces
  // are cubic in x), round-off 1e-16 / 1e-4; 1e-6 bounds both.
  const Mesh<2> mesh = distorted_disc();
  std::vector<Vec<2>> shifted = mesh.nodes;
  for (Vec<2>& x : shifted) x[1] += 0.3e-6;
  const std::vector<Vec<2>> w = random_velocities(mesh.nodes.size(), 21u);
  EXPECT_LT(volumetric_tangent_error(mesh, shifted, w), 1e-6);
  // Deformed (a uniform stretch 1 + s of r and z, tr E ~ 3 s): the left-out term is of order
  // tr E against the kept one of order 1, so the error halves with s (0.02 -> 0.01: ratio 2
  // within 10 %, the next order's share).
  const auto stretched = [&](double s) {
    std::vector<Vec<2>> x = mesh.nodes;
    for (Vec<2>& p : x) p *= 1.0 + s;
    return x;
  };
  const double large = volumetric_tangent_error(mesh, stretched(0.02), w);
  const double small = volumetric_tangent_error(mesh, stretched(0.01), w);
  EXPECT_GT(large, 1e-3);  // the left-out term is there
  EXPECT_NEAR(large / small, 2.0, 0.2);
  // Symmetric, negative (f = -w_K K w), the diagonal and the nodal blocks those of its columns.
  AxisymmetricSubstrateTerm term(0, mesh, kMaterial, 1000.0);
  ASSERT_TRUE(term.take_stiffness_implicitly());
  SystemState<2> state = distorted_disc_state(mesh);
  state.bodies[0].x = stretched(0.01);
  const std::size_t n = mesh.nodes.size();
  std::vector<Vec<2>> diagonal(n), off_diagonal(n), k_w(n), k_u(n), column(n), unit(n, Vec<2>::Zero());
  term.prepare_viscous_operator(state, 1e-8, diagonal, off_diagonal);
  const std::vector<Vec<2>> u = random_velocities(n, 22u);
  term.viscous_forces(w, k_w);
  term.viscous_forces(u, k_u);
  const fixtures::OperatorProducts products = fixtures::operator_products<2>(u, w, k_u, k_w);
  EXPECT_NEAR(products.u_k_w, products.w_k_u, 1e-12 * products.magnitude);  // the same products in another order: round-off
  EXPECT_LT(products.w_k_w, 0.0);
  double largest = 0.0, worst = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Matrix2d block = SymmetricBlock<2>{diagonal[i], off_diagonal[i]}.matrix();
    for (int d = 0; d < 2; ++d) {
      unit[i][d] = 1.0;
      term.viscous_forces(unit, column);
      unit[i][d] = 0.0;
      largest = std::max(largest, -column[i][d]);
      worst = std::max(worst, (block.col(d) + column[i]).cwiseAbs().maxCoeff());
    }
  }
  EXPECT_LT(worst, 1e-12 * largest);  // closed form against the operator's columns: round-off
  // Its explicit limit is then the 2 mu E part's: h / sqrt(2 mu / rho) on the squares of a box.
  const Mesh<2> box = make_box<2>(Vec<2>(0.0, -1e-6), Vec<2>(3e-6, 0.0), {6, 2});
  AxisymmetricSubstrateTerm implicit_box(0, box, kMaterial, 1000.0);
  ASSERT_TRUE(implicit_box.take_stiffness_implicitly());
  const std::vector<StepLimit> limits = implicit_box.step_limits(distorted_disc_state(box));
  ASSERT_EQ(limits.size(), 1u);
  EXPECT_EQ(limits[0].mechanism, "substrate_shear");
  EXPECT_TRUE(limits[0].additive);
  EXPECT_NEAR(limits[0].dt, 0.5e-6 / std::sqrt(2.0 * kMaterial.mu / 1000.0), 1e-12 * limits[0].dt);
}

// The neo-Hookean law's implicit lambda part: D = F^-T (P_lambda = lambda ln J F^-T, hoop entry
// 1 / F_thth). Shifted axially (ln J = 0, the left-out term -lambda ln J F^-T dF^T F^-T exactly 0)
// the operator is the whole derivative of the lambda forces: 1e-6 as for SVK (central differences
// ~1e-8, round-off 1e-16 / 1e-4). Stretched by 1 + s, the left-out term is of order ln J ~ 3 s
// against 1, so the error halves with s (ratio 2 within 10 %). lambda = 0 is refused.
TEST(AxisymmetricSubstrate, ImplicitVolumetricOperatorOfTheNeoHookeanLaw) {
  SvkMaterial neo_hookean = kMaterial;
  neo_hookean.law = substrate_law_index_of<NeoHookean>();
  const Mesh<2> mesh = distorted_disc();
  std::vector<Vec<2>> shifted = mesh.nodes;
  for (Vec<2>& x : shifted) x[1] += 0.3e-6;
  const std::vector<Vec<2>> w = random_velocities(mesh.nodes.size(), 23u);
  EXPECT_LT(volumetric_tangent_error(mesh, shifted, w, neo_hookean), 1e-6);
  const auto stretched = [&](double s) {
    std::vector<Vec<2>> x = mesh.nodes;
    for (Vec<2>& p : x) p *= 1.0 + s;
    return x;
  };
  const double large = volumetric_tangent_error(mesh, stretched(0.02), w, neo_hookean);
  const double small = volumetric_tangent_error(mesh, stretched(0.01), w, neo_hookean);
  EXPECT_GT(large, 1e-3);  // the left-out term is there
  EXPECT_NEAR(large / small, 2.0, 0.2);
  SvkMaterial no_lambda = neo_hookean;
  no_lambda.lambda = 0.0;
  AxisymmetricSubstrateTerm term(0, mesh, no_lambda, 1000.0);
  EXPECT_THROW(term.take_stiffness_implicitly(), std::invalid_argument);
}
