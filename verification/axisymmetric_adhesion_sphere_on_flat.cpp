// Verification: the adhesion between surfaces of revolution (adhesion/axisymmetric_adhesion_term.hpp)
// of a sphere over a flat, against the closed surface integral and against the 3D AdhesionTerm
// on the same surfaces.
//
// Exact value. Over an infinite flat top (normal e_z) the plane's integral of the cutoff kernel
// about a point at height h is 2 pi Int_h^rc K_c(s) s ds = -U_c(h) / (b1 b2), U_c the flat-gap
// energy of the cutoff kernel (flat_energy_with_cutoff), so the surface-surface energy is
// Pi = -Int_sphere n_z U_c(h) da. On a sphere of radius R whose pole is at gap g, with
// u = 1 - cos(theta) from the pole (h = g + R u, n_z = u - 1, da = 2 pi R^2 du):
//     Pi  = 2 pi R^2 Int_0^u_max (1 - u) U_c(g + R u) du,
//     F_z = -dPi/dg = -2 pi R^2 Int_0^u_max (1 - u) T_c(g + R u) du,   u_max = (rc - g) / R,
// by adaptive quadrature (GSL QAG, 1e-13) of the closed forms U_c, T_c.
//
// Scene. The printed law (beta = 3.3e28 /m^3, eps = 5e-16 J, s0 = 1 um), the project's cutoff
// rc = 5 s0, R = 6 s0, the pole 1 s0 above the top (the initial gap of the spreading studies;
// near the flat equilibrium gap g_c = 0.638 s0 the sag's second-order coefficient of F_z
// happens to change sign, which would hide the order). The meridian runs from the pole to
// the equator (beyond 74 degrees the sphere is farther than rc), chords with their nodes on the
// circle; the top z = 0 reaches rc beyond it in segments of s0/20; order 4 on both.
//
// Errors. (1) The chords' sag h^2 / (8R), second order in the chord count: Richardson's
// extrapolation of 120 and 240 chords removes it. (2) The top's meridional Gauss rule at the
// edge of each ring's cutoff disc (algebraic, 1e-10 at s0/20: the unit test's flat discs).
// (3) The azimuthal rule, 1e-11 at rc / s_min < 10. The 3D comparison revolves a 48-chord
// meridian into 64 and 128 sectors (bilinear quads: facets of the frustums, second order in the
// sectors, extrapolated) over a square top of cells s0/2 at order 4, one 16th of the azimuth
// times 16 (each sector sees the same plane).

#include "check.hpp"
#include "gsl_quadrature.hpp"
#include "flat_gap_case.hpp"
#include "helpers/bodies.hpp"
#include "adhesion/adhesion_term.hpp"
#include "adhesion/axisymmetric_adhesion_term.hpp"
#include "adhesion/surface_energy_kernel.hpp"

#include <cmath>
#include <cstdio>
#include <numbers>
#include <string>
#include <vector>

namespace {

using namespace cellspread;

constexpr double pi = std::numbers::pi;
constexpr double kS0 = 1.0e-6;  // m
constexpr double kCutoff = 5.0 * kS0;
constexpr double kRadius = 6.0 * kS0;
constexpr double kThetaEnd = pi / 2.0;  // the meridian ends at the equator

struct SphereOverFlat {
  double energy;  // J
  double force;   // N, on the sphere along z
};

/// Pi and F_z of the file comment.
SphereOverFlat exact_sphere_over_flat(const FlatGapLaw& law, double gap, verification::Quadratures& quadratures) {
  const double u_max = (kCutoff - gap) / kRadius;
  auto energy_density = [&](double u) { return (1.0 - u) * flat_energy_with_cutoff(law, gap + kRadius * u, kCutoff, 3); };
  auto traction_density = [&](double u) {
    return (1.0 - u) * flat_traction_with_cutoff(law, gap + kRadius * u, kCutoff, 3);
  };
  const double scale = 2.0 * pi * kRadius * kRadius;
  const double energy =
      quadratures.value(verification::integrate_interval(energy_density, 0.0, u_max, 0.0, 1e-13, quadratures.outer.get()));
  const double traction = quadratures.value(
      verification::integrate_interval(traction_density, 0.0, u_max, 0.0, 1e-13, quadratures.outer.get()));
  return {scale * energy, -scale * traction};
}

/// The sphere's meridian from the pole (at height gap on the axis) to the equator, `chords`
/// equal chords, outward (r grows along each face).
std::vector<Vec<2>> meridian_nodes(double gap, int chords) {
  std::vector<Vec<2>> nodes;
  for (int i = 0; i <= chords; ++i) {
    const double theta = kThetaEnd * i / chords;
    nodes.emplace_back(kRadius * std::sin(theta), gap + kRadius * (1.0 - std::cos(theta)));
  }
  return nodes;
}

/// The axisymmetric term on the meridian over a flat top reaching rc beyond the equator.
SphereOverFlat axisymmetric_sphere_over_flat(const FlatGapLaw& law, const std::vector<Vec<2>>& meridian) {
  const double top_radius = kRadius + kCutoff + 0.5 * kS0;
  const int top_segments = static_cast<int>(std::lround(20.0 * top_radius / kS0));
  Mesh<2> cell, top;
  cell.nodes = meridian;
  for (int i = 0; i <= top_segments; ++i) top.nodes.emplace_back(top_radius * i / top_segments, 0.0);
  std::vector<Mesh<2>::Face> cell_faces, top_faces;
  for (int i = 0; i + 1 < cell.node_count(); ++i) cell_faces.push_back({i, i + 1});
  for (int i = 0; i < top_segments; ++i) top_faces.push_back({i + 1, i});  // outward +z
  SystemState<2> state;
  state.bodies.push_back(fixtures::body_at_rest<2>("cell", cell, 1.0e-15));
  state.bodies.push_back(fixtures::body_at_rest<2>("substrate", top, 1.0e-15));
  AxisymmetricAdhesionTerm term(0, 1, cell_faces, top_faces, law, kCutoff, 0.5 * kS0, 4);
  BodyForces<2> forces = fixtures::zero_forces(state);
  const TermEvaluation evaluation = term.add_forces_and_evaluate(state, forces);
  double force = 0.0;
  for (const Vec<2>& f : forces[0]) force += f[1];
  return {evaluation.energy.stored, force};
}

/// The 3D AdhesionTerm on the meridian revolved into `sectors` sectors (one 16th of them
/// meshed, the force times 16) over a square top of cells s0/2, order 4.
double revolved_sphere_force(const FlatGapLaw& law, const std::vector<Vec<2>>& meridian, int sectors) {
  const int used = sectors / 16;
  const double half_width = kRadius + kCutoff + 0.5 * kS0;
  const int top_cells = static_cast<int>(std::lround(2.0 * 2.0 * half_width / kS0));
  Mesh<3> cell, top;
  cell.nodes.emplace_back(0.0, 0.0, meridian[0][1]);
  const int rings = static_cast<int>(meridian.size()) - 1;
  const auto node = [&](int i, int k) { return i == 0 ? 0 : 1 + (i - 1) * (used + 1) + k; };
  for (int i = 1; i <= rings; ++i) {
    for (int k = 0; k <= used; ++k) {
      const double phi = 2.0 * pi * k / sectors;
      cell.nodes.emplace_back(meridian[i][0] * std::cos(phi), meridian[i][0] * std::sin(phi), meridian[i][1]);
    }
  }
  std::vector<Mesh<3>::Face> cell_faces, top_faces;
  for (int i = 0; i < rings; ++i) {
    for (int k = 0; k < used; ++k) cell_faces.push_back({node(i, k), node(i, k + 1), node(i + 1, k + 1), node(i + 1, k)});
  }
  for (int j = 0; j <= top_cells; ++j) {
    for (int i = 0; i <= top_cells; ++i) {
      top.nodes.emplace_back(-half_width + 2.0 * half_width * i / top_cells, -half_width + 2.0 * half_width * j / top_cells,
                             0.0);
    }
  }
  for (int j = 0; j < top_cells; ++j) {
    for (int i = 0; i < top_cells; ++i) {
      const int a = j * (top_cells + 1) + i;
      top_faces.push_back({a, a + 1, a + top_cells + 2, a + top_cells + 1});  // outward +z
    }
  }
  SystemState<3> state;
  state.bodies.push_back(fixtures::body_at_rest<3>("cell", cell, 1.0e-15));
  state.bodies.push_back(fixtures::body_at_rest<3>("substrate", top, 1.0e-15));
  AdhesionTerm<3> term(0, 1, cell_faces, top_faces, law, kCutoff, 0.5 * kS0, 4);
  BodyForces<3> forces = fixtures::zero_forces(state);
  term.add_forces(state, forces);
  double force = 0.0;
  for (const Vec<3>& f : forces[0]) force += f[2];
  return 16.0 * force;
}

}  // namespace

int main() {
  verification::Checks checks("axisymmetric_adhesion_sphere_on_flat (sphere R = 6 s0, 1 s0 above a flat, rc = 5 s0)");
  verification::Quadratures quadratures;
  const FlatGapLaw law = verification::printed_flat_gap_law();
  const double gap = 1.0 * kS0;
  const SphereOverFlat exact = exact_sphere_over_flat(law, gap, quadratures);

  const SphereOverFlat coarse = axisymmetric_sphere_over_flat(law, meridian_nodes(gap, 120));
  const SphereOverFlat fine = axisymmetric_sphere_over_flat(law, meridian_nodes(gap, 240));
  const SphereOverFlat extrapolated{(4.0 * fine.energy - coarse.energy) / 3.0, (4.0 * fine.force - coarse.force) / 3.0};
  std::printf("exact: Pi = %.12e J, F_z = %.12e N; F / exact - 1 at 120, 240 chords: %.3e, %.3e\n", exact.energy,
              exact.force, coarse.force / exact.force - 1.0, fine.force / exact.force - 1.0);
  checks.relative("F_z, 240 chords (N)", fine.force, exact.force, 1e-4,
                  "the chords' sag h^2 / 8R, second order (5.1e-5 here)");
  checks.relative("F_z, extrapolated from 120 and 240 chords (N)", extrapolated.force, exact.force, 1e-6,
                  "the sag removed (5e-9 left): the top's quadrature and the azimuthal rule, 1e-10 each");
  checks.relative("Pi, extrapolated from 120 and 240 chords (J)", extrapolated.energy, exact.energy, 1e-6, "as F_z");
  checks.absolute("observed order of F_z in the chords, 120 to 240",
                  std::log2((coarse.force - exact.force) / (fine.force - exact.force)), 2.0, 0.05,
                  "the sag is the leading error: exactly second order");

  // The 3D term on the same surfaces: the 48-chord meridian revolved.
  const std::vector<Vec<2>> meridian = meridian_nodes(gap, 48);
  const double axisymmetric = axisymmetric_sphere_over_flat(law, meridian).force;
  const double force_64 = revolved_sphere_force(law, meridian, 64);
  const double force_128 = revolved_sphere_force(law, meridian, 128);
  const double revolved = (4.0 * force_128 - force_64) / 3.0;
  std::printf("3D term on the revolved 48-chord meridian / axisymmetric - 1: %.3e (64 sectors), %.3e (128)\n",
              force_64 / axisymmetric - 1.0, force_128 / axisymmetric - 1.0);
  checks.relative("3D AdhesionTerm F_z, extrapolated from 64 and 128 sectors (N)", revolved, axisymmetric, 1e-4,
                  "the facets of the frustums removed (2e-7 left): the 3D top's quadrature, cells s0/2 at order 4");
  checks.absolute("GSL quadratures that missed 1e-13", quadratures.failed, 0.0, 0.0, "the exact value's accuracy");
  return checks.exit_code();
}
