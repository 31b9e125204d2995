// Unit tests of the Lennard-Jones adhesion law (Fan & Li, Eq. 6-12) and its flat-gap form.

#include "adhesion/lennard_jones.hpp"

#include <Eigen/Core>
#include <Eigen/Geometry>  // cross product
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

namespace {

// Printed set (Section 3): beta_c = beta_s = 3.3e28 /m^3, eps = 5e-16 J, s0 = 1 um.
cellspread::FlatGapLaw printed_law() { return {3.3e28, 3.3e28, {5.0e-16, 1.0e-6}}; }

}  // namespace

TEST(AdhesionLennardJones, PotentialHasWellMinusEpsilonAtSigma0) {
  const cellspread::LennardJones lj{5.0e-16, 1.0e-6};
  EXPECT_NEAR(cellspread::lj_potential(lj, lj.sigma0), -lj.epsilon, 1e-15 * lj.epsilon);
}

TEST(AdhesionPsi, EqualsMinusFiveNinthsEpsilonAtSigma0) {
  const cellspread::LennardJones lj{5.0e-16, 1.0e-6};
  EXPECT_NEAR(cellspread::psi(lj, lj.sigma0), -5.0 / 9.0 * lj.epsilon, 1e-15 * lj.epsilon);
}

TEST(AdhesionPsi, ChangesSignAtSixToMinusOneSixthSigma0) {
  const cellspread::LennardJones lj{5.0e-16, 1.0e-6};
  const double s = std::pow(6.0, -1.0 / 6.0) * lj.sigma0;
  EXPECT_NEAR(cellspread::psi(lj, s), 0.0, 1e-14 * lj.epsilon);
}

TEST(AdhesionPsi, DerivativeMatchesCentralDifference) {
  const cellspread::LennardJones lj{5.0e-16, 1.0e-6};
  for (const double s_over_s0 : {0.6, 0.9, 1.0, 1.3, 3.0}) {
    const double s = s_over_s0 * lj.sigma0;
    const double h = 1e-6 * s;
    const double fd = (cellspread::psi(lj, s + h) - cellspread::psi(lj, s - h)) / (2.0 * h);
    const double exact = cellspread::dpsi_ds(lj, s);
    EXPECT_NEAR(fd, exact, 1e-7 * (std::fabs(exact) + lj.epsilon / s)) << "s/s0 = " << s_over_s0;
  }
}

TEST(AdhesionFlatGap, PrintedSetEquilibriumGap) {
  const auto law = printed_law();
  const double g = cellspread::flat_equilibrium_gap(law);
  EXPECT_NEAR(g, 6.37e-7, 0.005e-7);  // 3 digits
  EXPECT_NEAR(cellspread::flat_traction(law, g), 0.0, 1e-12 * cellspread::flat_peak_traction(law));
}

TEST(AdhesionFlatGap, PrintedSetAdhesionWork) {
  const auto law = printed_law();
  const double w = cellspread::flat_adhesion_work(law);
  EXPECT_NEAR(w, 5.27e17, 0.01 * 5.27e17);
  EXPECT_NEAR(w, -cellspread::flat_energy(law, cellspread::flat_equilibrium_gap(law)), 1e-12 * w);
}

TEST(AdhesionFlatGap, PrintedSetPeakTraction) {
  const auto law = printed_law();
  const double t = cellspread::flat_peak_traction(law);
  EXPECT_NEAR(t, 8.5e23, 0.01 * 8.5e23);
  const double g_peak = cellspread::flat_peak_traction_gap(law);
  EXPECT_NEAR(cellspread::flat_traction(law, g_peak), t, 1e-12 * t);
  EXPECT_NEAR(cellspread::flat_stiffness(law, g_peak), 0.0,
              1e-12 * cellspread::flat_stiffness_at_equilibrium(law));
  // It is a maximum of the attraction.
  EXPECT_LT(cellspread::flat_traction(law, 0.99 * g_peak), t);
  EXPECT_LT(cellspread::flat_traction(law, 1.01 * g_peak), t);
}

TEST(AdhesionFlatGap, SignConventionPositiveIsAttractive) {
  const auto law = printed_law();
  const double g_star = cellspread::flat_equilibrium_gap(law);
  EXPECT_LT(cellspread::flat_traction(law, 0.9 * g_star), 0.0);  // repulsive core
  EXPECT_GT(cellspread::flat_traction(law, 1.1 * g_star), 0.0);  // attraction
  EXPECT_GT(cellspread::flat_stiffness_at_equilibrium(law), 0.0);
}

TEST(AdhesionFlatGap, StiffnessEqualsFiniteDifferenceOfTraction) {
  const auto law = printed_law();
  const double s0 = law.lj.sigma0;
  for (const double g_over_s0 : {0.55, 0.637, 0.7, 1.0, 2.0, 4.0}) {
    const double g = g_over_s0 * s0;
    const double h = 1e-6 * g;
    const double fd =
        (cellspread::flat_traction(law, g + h) - cellspread::flat_traction(law, g - h)) / (2.0 * h);
    const double exact = cellspread::flat_stiffness(law, g);
    // Scale: the magnitude of the stiffness' two terms, since dT/dg changes sign at 5^(-1/6) s0.
    const double x = s0 / g;
    const double scale = 4.0 * std::numbers::pi / 3.0 * law.beta_1 * law.beta_2 * law.lj.epsilon * s0 * s0 *
                         (3.0 * std::pow(x, 10.0) / 20.0 + 3.0 * std::pow(x, 4.0) / 4.0);
    EXPECT_NEAR(fd, exact, 1e-7 * scale) << "g/s0 = " << g_over_s0;
  }
  const double g_star = cellspread::flat_equilibrium_gap(law);
  EXPECT_NEAR(cellspread::flat_stiffness(law, g_star), cellspread::flat_stiffness_at_equilibrium(law),
              1e-12 * cellspread::flat_stiffness_at_equilibrium(law));
}

TEST(AdhesionSurfaceForce, FacingParallelSurfacesGiveEqualAndOppositeForces) {
  const auto law = printed_law();
  const double s0 = law.lj.sigma0;
  const Eigen::Vector3d n1(0.0, 0.0, 1.0);  // body 1 below its surface z = 0
  const Eigen::Vector3d n2(0.0, 0.0, -1.0);  // body 2 above its surface z = g
  for (const double g_over_s0 : {0.5, 0.637, 1.0, 2.5}) {
    for (const double offset : {0.0, 0.3, 1.7}) {
      const Eigen::Vector3d s1(0.2 * s0, -0.1 * s0, 0.0);
      const Eigen::Vector3d s2 = s1 + Eigen::Vector3d(offset * s0, 0.5 * offset * s0, g_over_s0 * s0);
      const Eigen::Vector3d s12 = s2 - s1;
      const Eigen::Vector3d f1 =
          cellspread::surface_force_on_1<3>(n1, n2, s12, law.beta_1, law.beta_2, law.lj);
      const Eigen::Vector3d f2 =
          cellspread::surface_force_on_2<3>(n1, n2, s12, law.beta_1, law.beta_2, law.lj);
      EXPECT_LE((f1 + f2).norm(), 1e-15 * f1.norm()) << g_over_s0 << " " << offset;
      // Direction: along n2 with magnitude b1 b2 g |psi(s)|.
      const double expected = law.beta_1 * law.beta_2 * g_over_s0 * s0 *
                              cellspread::psi(law.lj, s12.norm());
      EXPECT_NEAR(f1.dot(n2), expected, 1e-14 * std::fabs(expected));
      EXPECT_NEAR(f1.head<2>().norm(), 0.0, 1e-15 * std::fabs(expected));
    }
  }
  // Attraction at long range pulls body 1 towards body 2 (+z).
  const Eigen::Vector3d far(0.0, 0.0, 2.0 * s0);
  EXPECT_GT(cellspread::surface_force_on_1<3>(n1, n2, far, law.beta_1, law.beta_2, law.lj)(2), 0.0);
}

TEST(AdhesionSurfaceForce, TwoDimensionalInstantiationUsesTheSameContraction) {
  const cellspread::LennardJones lj{5.0e-16, 1.0e-6};
  const Eigen::Vector2d n1(0.0, 1.0);
  const Eigen::Vector2d n2(0.6, -0.8);
  const Eigen::Vector2d s12(0.3e-6, 0.9e-6);
  const Eigen::Vector2d f1 = cellspread::surface_force_on_1<2>(n1, n2, s12, 2.0, 3.0, lj);
  const Eigen::Vector2d expected = 6.0 * s12.dot(n1) * cellspread::psi(lj, s12.norm()) * n2;
  EXPECT_NEAR((f1 - expected).norm(), 0.0, 1e-15 * expected.norm());
}

TEST(AdhesionSurfaceForce, PairSumForNonParallelNormalsIsPsiTimesS12CrossN2CrossN1) {
  // Eq. 9 + Eq. 12 for one pair: b1 b2 psi [n2 (s12.n1) - n1 (s12.n2)] = b1 b2 psi s12 x (n2 x n1),
  // zero only when n1 and n2 are parallel (documents that the pair law is not antisymmetric).
  const cellspread::LennardJones lj{5.0e-16, 1.0e-6};
  const Eigen::Vector3d n1 = Eigen::Vector3d(0.1, 0.0, 1.0).normalized();
  const Eigen::Vector3d n2 = Eigen::Vector3d(0.0, 0.2, -1.0).normalized();
  const Eigen::Vector3d s12(0.3e-6, -0.2e-6, 0.8e-6);
  const Eigen::Vector3d sum = cellspread::surface_force_on_1<3>(n1, n2, s12, 2.0, 3.0, lj) +
                              cellspread::surface_force_on_2<3>(n1, n2, s12, 2.0, 3.0, lj);
  const Eigen::Vector3d expected = 6.0 * cellspread::psi(lj, s12.norm()) * s12.cross(n2.cross(n1));
  EXPECT_GT(expected.norm(), 0.0);
  EXPECT_NEAR((sum - expected).norm(), 0.0, 1e-14 * expected.norm());
}
