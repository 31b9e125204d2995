// The axisymmetric Q1 element (fem/axisymmetric.hpp) with the substrate's laws: forces are minus
// the derivative of the revolved energy, a uniform radial-axial stretch is reproduced with zero
// interior forces (the patch test with the hoop terms), and a rigid axial shift stores nothing.

#include "fem/axisymmetric.hpp"
#include "substrate/neo_hookean_law.hpp"
#include "substrate/svk_law.hpp"

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <random>
#include <vector>

namespace {

using namespace cellspread;

/// A substrate law as the element asks for it: P(F) and W.
template <class Law>
struct LawStress {
  SvkMaterial material;
  Eigen::Matrix3d stress(const Eigen::Matrix3d& f, double& energy) const {
    return Law::template point<3, true>(material, f - Eigen::Matrix3d::Identity(), energy);
  }
};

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

}  // namespace
