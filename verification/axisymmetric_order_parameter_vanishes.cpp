// Verification: the orientation order parameter of Eq. 46 vanishes in the axisymmetric twin
// (cell/axisymmetric_nematic_term.hpp). For a director field without swirl, h = (h_r, h_z, 0),
// the nematic stress of Eq. 25 has no r-theta or z-theta parts, so the dipole m = e_ijk sigma_jk e_i
// (Eq. 43) is azimuthal, m = (sigma_zr - sigma_rz) e_theta, and so is p = m - R m0 (Eq. 44; R turns
// about e_theta). The material axis n = R n0 (or h / |h|) lies in the meridional plane, normal to
// e_theta, so cos theta-bar = (p / |p|) . n = 0 identically: the analytic value asserted here,
// |p . n| <= 1e-10 |p| |n| at every element (round-off of a dot product whose terms are 0).
//
// The run: a free oblate drop (no substrate), the paper's cell (R = 5 um, kappa = 2.2e8 Pa,
// mu = 1e-2 Pa s, rho = 1e3 kg/m^3, gamma_cm = 7.28e-2 N/m) stretched to semi-axes a = 1.15 R,
// c = R / 1.15^2 (the sphere's volume), relaxing under its surface tension (TensionTerm with the
// revolved surface) while the director, radial at t = 0 about the centre on the axis and held to
// the outer normals, is carried and driven by the flow (the paper's nematic constants). The meridian
// is make_ball<2> (n = 6, L = 3) cut at r = 0, the axis nodes held radially; automatic dt (safety
// 0.5), 10,000 steps to 5.6 us (0.28 t0), the drop's speed peaking near 1 m/s and decaying to 1e-2.
// p = m - m0 grows from 0: the discrete hedgehog has an m0 of up to 4.1e4 Pa in the first layer
// under the oblate surface (where the anchored normals part from the radial director), and the
// director relaxes within R^2 / gamma = 0.25 us towards the smooth x / R, whose m is small, so
// |p| ~ |m0| from then on. Checked at five instants, with both axes of Eq. 46 (initial, current).
// Also asserted: h_r = 0 exactly at every axis node after every step (the symmetry the twin enforces).
// Once the scene builds the twin's director (mesh.geometry = "axisymmetric"), a spreading run of it
// can replace this hand-built drop.

#include "cell/axisymmetric_fluid_term.hpp"
#include "cell/axisymmetric_nematic_term.hpp"
#include "check.hpp"
#include "helpers/bodies.hpp"
#include "interfaces/tension_term.hpp"
#include "mesh/generators.hpp"
#include "solver/leapfrog_integrator.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <vector>

namespace {

using namespace cellspread;

struct OrderMeasure {
  double largest_order = 0.0;  ///< max_e |cos theta-bar| = |p . n| / (|p| |n|) (0 where p = 0), -
  double largest_p = 0.0;      ///< max_e |p_theta|, Pa
  double largest_m = 0.0;      ///< max_e |m_theta|, Pa
};

OrderMeasure measure(AxisymmetricNematicTerm& term, const SystemState<2>& state) {
  OrderMeasure m;
  for (const NematicAxis axis : {NematicAxis::initial, NematicAxis::current}) {
    const NematicElementFields<2> fields = term.element_fields(state, axis);
    for (int e = 0; e < term.element_count(); ++e) {
      m.largest_order = std::max(m.largest_order, std::fabs(fields.orientation_order[e]));
      m.largest_p = std::max(m.largest_p, std::fabs(fields.polarization[e][0]));
      m.largest_m = std::max(m.largest_m, std::fabs(fields.dipole[e][0]));
    }
  }
  return m;
}

}  // namespace

int main() {
  verification::Checks checks("axisymmetric_order_parameter_vanishes (Eq. 46 in the twin: p azimuthal, n meridional)");
  const double radius = 5.0e-6;
  Mesh<2> mesh = meridional_half(make_ball<2>({radius, 6, 3, 0.4, 1.0}, Vec<2>::Zero()));
  const double stretch = 1.15;
  for (Vec<2>& x : mesh.nodes) x = Vec<2>(stretch * x[0], x[1] / (stretch * stretch));

  SystemState<2> state;
  state.bodies.push_back(fixtures::body_at_rest<2>("cell", mesh));
  for (const int node : mesh.node_sets.at("axis")) state.bodies[0].fixed[node] |= 1u;
  ForceTerms<2> terms;
  auto fluid = std::make_unique<AxisymmetricCellFluidTerm>(0, mesh, CellFluid{2.2e8, 1.0e-2}, 1.0e3);
  state.bodies[0].mass = fluid->lumped_masses();
  terms.push_back(std::move(fluid));
  TensionParams tension;
  tension.gamma_cm = 7.28e-2;
  tension.gamma_cs = 1.35e-2;
  tension.contact_transition = 1.0e-9;  // no substrate: every face free, w = 0
  terms.push_back(std::make_unique<TensionTerm<2>>(0, mesh.face_sets.at("outer"), -1, std::vector<Mesh<2>::Face>{},
                                                   tension, 1.0e3, 0.0, SurfaceGeometry::revolved));
  const NematicParams constants;  // the paper's
  auto nematic = std::make_unique<AxisymmetricNematicTerm>(
      0, mesh, mesh.face_sets.at("outer"), constants, AxisymmetricNematicTerm::radial_director(mesh.nodes, Vec<2>::Zero()));
  AxisymmetricNematicTerm& term = *nematic;
  terms.push_back(std::move(nematic));

  LeapfrogIntegrator<2> integrator(state, terms, IntegratorOptions{});
  integrator.initialize();
  double worst_order = 0.0, worst_axis = 0.0, largest_p = 0.0;
  for (const int until : {0, 500, 2000, 5000, 10000}) {
    while (state.step < until) {
      integrator.step();
      for (const int node : term.axis_nodes()) worst_axis = std::max(worst_axis, std::fabs(term.director()[node][0]));
    }
    const OrderMeasure m = measure(term, state);
    double largest_speed = 0.0;
    for (const Vec<2>& v : state.bodies[0].v) largest_speed = std::max(largest_speed, v.norm());
    std::printf("step %5lld  t = %.4e s  max|v| = %.3e m/s  max|m| = %.4e Pa  max|p| = %.4e Pa  max|cos theta-bar| = %.3e\n",
                state.step, state.time, largest_speed, m.largest_m, m.largest_p, m.largest_order);
    worst_order = std::max(worst_order, m.largest_order);
    largest_p = std::max(largest_p, m.largest_p);
  }
  checks.absolute("max over elements and instants of |p . n| / (|p| |n|)", worst_order, 0.0, 1e-10,
                  "p = p_theta e_theta, n in the meridional plane: the products are 0, round-off at most");
  checks.absolute("max over steps of |h_r| at the axis nodes", worst_axis, 0.0, 0.0,
                  "the symmetry condition h_r = 0 on the axis, enforced exactly every step");
  // Not vacuous: p has grown from its value 0 at t = 0. Scale: eta / R^2 = 2e3 Pa, the molecular
  // field of the hedgehog (Eq. 45).
  checks.at_least("max |p_theta| over the run / (1e-6 eta / R^2)", largest_p / (1e-6 * constants.eta / (radius * radius)), 1.0,
                  "p must be non-zero for the check of its direction to mean anything");
  return checks.exit_code();
}
