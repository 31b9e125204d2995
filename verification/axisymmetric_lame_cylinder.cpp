// Verification: the axisymmetric Q1 element (fem/axisymmetric.hpp) with St. Venant-Kirchhoff
// against Lame's thick-walled cylinder. A cylinder a <= r <= b under internal pressure p, held
// axially (plane strain, u_z = 0), small strain (p = 1e-4 E): the radial displacement is
//   u(r) = (1 + nu) p a^2 / (E (b^2 - a^2)) ((1 - 2 nu) r + b^2 / r).
// The mesh is 16 quads across the wall and one along the axis, its nodes' r the only unknowns;
// the static equilibrium f_int(u) + f_p = 0 is solved by Newton's method with the tangent from
// central differences of the element forces (exact for the quadratic energy of the linear
// regime, to their round-off). The pressure acts on the inner face's two nodal rings,
// p 2 pi a dz / 2 each, in the reference configuration (a dead load: at strain 1e-4 the
// follower's difference is 1e-4 relative).
// Checked at nu = 0.3 on 16 elements, and at the paper's nu = 0.493 on 16, 32 and 64: there the
// error is second order too but its constant 19x larger (lambda = 70 mu: the fully integrated
// Q1 stiffens where its bilinear field cannot keep tr(E) at its Gauss points; 1.45 % on 16
// elements, 0.37 % on 32, 0.10 % on 64), the reason a near-incompressible substrate needs its
// contact zone refined, or a volumetric treatment, before it is trusted to 0.5 %.

#include "check.hpp"
#include "fem/axisymmetric.hpp"
#include "substrate/axisymmetric_elastic_term.hpp"
#include "substrate/svk_law.hpp"

#include <Eigen/Dense>

#include <cmath>
#include <cstdio>
#include <numbers>
#include <string>
#include <vector>

namespace {

using namespace cellspread;

using SvkStress = AxisymmetricLawStress<StVenantKirchhoff>;

constexpr double kInner = 1e-6, kOuter = 2e-6, kHeight = 0.25e-6;  // m
constexpr double kYoungs = 2.2e5;  // Pa, the paper's substrate

/// The net nodal forces along r of the two rows of nodes (row 0 at z = 0, row 1 at z = H),
/// node i of a row at r_i, with radial displacements u (2 (n + 1) values, row by row).
std::vector<double> radial_forces(const SvkStress& law, const std::vector<double>& u, int elements) {
  const int nodes = elements + 1;
  std::vector<double> f(2 * nodes, 0.0);
  for (int e = 0; e < elements; ++e) {
    const double r0 = kInner + (kOuter - kInner) * e / elements;
    const double r1 = kInner + (kOuter - kInner) * (e + 1) / elements;
    const std::array<int, 4> corner{e, e + 1, nodes + e + 1, nodes + e};  // VTK order
    Q1<2>::NodalVectors reference, current, forces;
    reference << r0, r1, r1, r0, 0.0, 0.0, kHeight, kHeight;
    current = reference;
    for (int a = 0; a < 4; ++a) current(0, a) += u[corner[a]];
    axisymmetric_element_forces(law, reference, current, forces);
    for (int a = 0; a < 4; ++a) f[corner[a]] += forces(0, a);
  }
  return f;
}

double lame_displacement(double r, double pressure, double nu) {
  return (1.0 + nu) * pressure * kInner * kInner / (kYoungs * (kOuter * kOuter - kInner * kInner)) *
         ((1.0 - 2.0 * nu) * r + kOuter * kOuter / r);
}

/// The radial displacements of the cylinder on `elements` quads across the wall (row by row).
std::vector<double> solve_cylinder(double nu, double pressure, int elements) {
  const SvkMaterial material = svk_from_young_poisson(kYoungs, nu);
  const SvkStress law{material};
  const int nodes = elements + 1, unknowns = 2 * nodes;
  Eigen::VectorXd load = Eigen::VectorXd::Zero(unknowns);
  for (const int inner : {0, nodes}) load[inner] = pressure * 2.0 * std::numbers::pi * kInner * kHeight / 2.0;
  std::vector<double> u(unknowns, 0.0);
  const double step = 1e-6 * lame_displacement(kInner, pressure, nu);  // m: central differences
  for (int newton = 0; newton < 4; ++newton) {
    const std::vector<double> f = radial_forces(law, u, elements);
    Eigen::VectorXd residual(unknowns);
    for (int i = 0; i < unknowns; ++i) residual[i] = f[i] + load[i];
    Eigen::MatrixXd tangent(unknowns, unknowns);
    for (int j = 0; j < unknowns; ++j) {
      std::vector<double> plus = u, minus = u;
      plus[j] += step;
      minus[j] -= step;
      const std::vector<double> fp = radial_forces(law, plus, elements), fm = radial_forces(law, minus, elements);
      for (int i = 0; i < unknowns; ++i) tangent(i, j) = -(fp[i] - fm[i]) / (2.0 * step);
    }
    const Eigen::VectorXd delta = tangent.ldlt().solve(residual);
    for (int i = 0; i < unknowns; ++i) u[i] += delta[i];
  }
  return u;
}

}  // namespace

int main() {
  verification::Checks checks("axisymmetric_lame_cylinder (thick-walled cylinder, internal pressure, plane strain)");
  const double pressure = 1e-4 * kYoungs;  // Pa: strains ~1e-4, the small-strain regime
  const char* small_strain = "the strain 1e-4 of the finite-strain law and of the dead load (1e-4 relative)";
  {
    const std::vector<double> u = solve_cylinder(0.3, pressure, 16);
    checks.relative("nu = 0.3, 16 elements: u_r at r = a (m)", u[0], lame_displacement(kInner, pressure, 0.3), 5e-3,
                    std::string("Q1, second order in h (~1e-3 here); ") + small_strain);
    checks.relative("nu = 0.3, 16 elements: u_r at r = b (m)", u[16], lame_displacement(kOuter, pressure, 0.3), 5e-3,
                    "as at r = a");
    checks.relative("nu = 0.3: the top row's u_r equals the bottom row's", u[17], u[0], 1e-9,
                    "a field uniform in z: both rows carry the same load (Newton's convergence)");
  }
  const double exact = lame_displacement(kInner, pressure, 0.493);
  double errors[3];
  const int meshes[3] = {16, 32, 64};
  for (int m = 0; m < 3; ++m) errors[m] = std::fabs(solve_cylinder(0.493, pressure, meshes[m])[0] - exact) / exact;
  std::printf("nu = 0.493: relative error of u_r(a) on 16 / 32 / 64 elements: %.3e / %.3e / %.3e\n", errors[0], errors[1],
              errors[2]);
  checks.relative("nu = 0.493, 64 elements: u_r at r = a, relative error", errors[2], 0.0, 5e-3,
                  std::string("second order with the near-incompressible constant (1e-3 here); ") + small_strain, 1.0);
  checks.absolute("nu = 0.493: observed order, 32 to 64 elements", std::log2(errors[1] / errors[2]), 2.0, 0.25,
                  "second order; one pair of meshes reads it to a tenth (16 / 32: 1.96, 32 / 64: 1.91)");
  return checks.exit_code();
}
